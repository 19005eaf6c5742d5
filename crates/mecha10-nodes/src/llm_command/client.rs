//! One chat-completions exchange (OpenAI's wire format, which Ollama, llama.cpp's server and
//! vLLM speak too), with every way it can fail said in words and the API key kept out of
//! every one of them.

use std::io::Read as _;
use std::time::Duration;

use serde_json::{json, Value};

use super::action::excerpt;

/// The most of an answer read: a chat answer is a few kilobytes.
const MAX_ANSWER_BYTES: u64 = 1 << 20;

/// A chat-completions endpoint and how to call it.
#[derive(Clone)]
pub(crate) struct Client {
    agent: ureq::Agent,
    /// `<base_url>/chat/completions`.
    url: String,
    key: Option<String>,
    pub(crate) model: String,
    pub(crate) temperature: f64,
    pub(crate) max_tokens: u32,
}

impl std::fmt::Debug for Client {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Never the key.
        f.debug_struct("Client")
            .field("url", &self.url)
            .field("model", &self.model)
            .field("key", &self.key.as_ref().map(|_| "<set>"))
            .finish()
    }
}

impl Client {
    pub(crate) fn new(
        base_url: &str,
        key: Option<String>,
        model: String,
        temperature: f64,
        max_tokens: u32,
        timeout: Duration,
    ) -> Client {
        let agent = crate::http::agent(
            crate::http::Timeouts {
                connect: timeout,
                response: timeout,
                total: Some(timeout),
            },
            false,
        );
        Client {
            agent,
            url: format!("{}/chat/completions", base_url.trim_end_matches('/')),
            key,
            model,
            temperature,
            max_tokens,
        }
    }

    /// Where requests go.
    pub(crate) fn url(&self) -> &str {
        &self.url
    }

    /// Asks `user` under the `system` prompt; the answer's text, or why there is none. Blocks:
    /// call it off the runtime's workers.
    pub(crate) fn complete(&self, system: &str, user: &str) -> Result<String, String> {
        self.exchange(system, user)
            .map_err(|e| redact(&e, self.key.as_deref()))
    }

    fn exchange(&self, system: &str, user: &str) -> Result<String, String> {
        let body = json!({
            "model": self.model,
            "temperature": self.temperature,
            "max_tokens": self.max_tokens,
            "response_format": { "type": "json_object" },
            "messages": [
                { "role": "system", "content": system },
                { "role": "user", "content": user },
            ],
        });
        let mut request = self
            .agent
            .post(&self.url)
            .header("Content-Type", "application/json");
        if let Some(key) = &self.key {
            request = request.header("Authorization", &format!("Bearer {key}"));
        }
        let mut response = request
            .send(body.to_string())
            .map_err(|e| format!("calling {}: {}", self.url, crate::http::describe(&e)))?;
        let status = response.status().as_u16();
        let mut text = String::new();
        response
            .body_mut()
            .as_reader()
            .take(MAX_ANSWER_BYTES)
            .read_to_string(&mut text)
            .map_err(|e| {
                format!(
                    "reading the answer of {}: {}",
                    self.url,
                    crate::http::io_reason(&e)
                )
            })?;
        if !(200..300).contains(&status) {
            let said = serde_json::from_str::<Value>(&text)
                .ok()
                .and_then(|v| {
                    v.pointer("/error/message")
                        .and_then(Value::as_str)
                        .map(str::to_owned)
                })
                .unwrap_or_else(|| excerpt(&text, 200));
            let said = if said.is_empty() {
                String::new()
            } else {
                format!(": {said}")
            };
            return Err(format!(
                "the LLM server answered HTTP {status}{}{said}",
                crate::http::status_text(status)
            ));
        }
        content_of(&text)
    }
}

/// The assistant's text in a chat-completions answer, or why there is none (a refusal, a
/// content filter, an answer cut off, a body that is not the format).
pub(crate) fn content_of(body: &str) -> Result<String, String> {
    let value: Value = serde_json::from_str(body).map_err(|_| {
        format!(
            "the LLM server's answer is not chat-completions JSON: {}",
            excerpt(body, 200)
        )
    })?;
    let choice = value.pointer("/choices/0").ok_or_else(|| {
        format!(
            "the LLM server's answer has no choices: {}",
            excerpt(body, 200)
        )
    })?;
    let finish = choice.get("finish_reason").and_then(Value::as_str);
    let message = choice.get("message");
    if let Some(refusal) = message
        .and_then(|m| m.get("refusal"))
        .and_then(Value::as_str)
        .filter(|r| !r.trim().is_empty())
    {
        return Err(format!("the model refused: {}", excerpt(refusal, 200)));
    }
    if finish == Some("content_filter") {
        return Err("the model refused: its provider's content filter stopped the answer".into());
    }
    let content = message
        .and_then(|m| m.get("content"))
        .and_then(Value::as_str)
        .unwrap_or("");
    if content.trim().is_empty() {
        return Err(format!(
            "the model's answer is empty (finish_reason {})",
            finish.unwrap_or("not given")
        ));
    }
    if finish == Some("length") {
        return Err(format!(
            "the model's answer was cut off at max_tokens: {}",
            excerpt(content, 200)
        ));
    }
    Ok(content.to_owned())
}

/// `text` without `key`, and without anything shaped like an OpenAI key (`sk-…`): servers
/// echo part of a wrong key back in their 401s.
pub(crate) fn redact(text: &str, key: Option<&str>) -> String {
    let mut out = match key.filter(|k| k.len() >= 4) {
        Some(key) => text.replace(key, "[redacted]"),
        None => text.to_owned(),
    };
    let mut from = 0;
    while let Some(at) = out[from..].find("sk-").map(|i| i + from) {
        let token_len = out[at + 3..]
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '*'))
            .unwrap_or(out.len() - at - 3);
        let starts_word = at == 0 || !out.as_bytes()[at - 1].is_ascii_alphanumeric();
        if starts_word && token_len >= 6 {
            out.replace_range(at..at + 3 + token_len, "sk-[redacted]");
            from = at + "sk-[redacted]".len();
        } else {
            from = at + 3;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_taken_out_of_any_text() {
        assert_eq!(
            redact("bad key sk-abcdef123456 given", None),
            "bad key sk-[redacted] given"
        );
        assert_eq!(
            redact("Incorrect API key provided: sk-proj-****wxyz.", None),
            "Incorrect API key provided: sk-[redacted]."
        );
        assert_eq!(
            redact("token hunter2hunter2 leaked", Some("hunter2hunter2")),
            "token [redacted] leaked"
        );
        // Words that merely contain the letters stay.
        assert_eq!(redact("risk-free task-sk-1", None), "risk-free task-sk-1");
    }

    #[test]
    fn answers_give_their_text_or_say_why_not() {
        let ok = r#"{"choices": [{"message": {"role": "assistant", "content": "{\"reply\": \"hi\"}"}, "finish_reason": "stop"}]}"#;
        assert_eq!(content_of(ok).unwrap(), r#"{"reply": "hi"}"#);
        let refused = r#"{"choices": [{"message": {"content": null, "refusal": "I can't help with that."}, "finish_reason": "stop"}]}"#;
        assert_eq!(
            content_of(refused).unwrap_err(),
            "the model refused: I can't help with that."
        );
        let filtered =
            r#"{"choices": [{"message": {"content": ""}, "finish_reason": "content_filter"}]}"#;
        assert!(content_of(filtered).unwrap_err().contains("content filter"));
        let cut = r#"{"choices": [{"message": {"content": "{\"reply\": \"a lo"}, "finish_reason": "length"}]}"#;
        assert!(content_of(cut)
            .unwrap_err()
            .contains("cut off at max_tokens"));
        assert!(content_of("<html>gateway</html>")
            .unwrap_err()
            .contains("not chat-completions JSON: <html>gateway</html>"));
        assert!(content_of(r#"{"choices": []}"#)
            .unwrap_err()
            .contains("no choices"));
    }
}
