//! A small Chrome DevTools Protocol client for the web view's browser test: headless
//! chromium in its own process group and profile, one page target attached in flat session
//! mode, and what a test needs of it — navigate, evaluate, wait for a predicate, a real mouse
//! click, a screenshot — plus every console error, uncaught exception and browser-side error
//! the page produced. Chromium (and everything it started) is killed when the [`Browser`] is
//! dropped.
#![allow(dead_code)]

use std::collections::HashMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use base64::Engine as _;
use futures_util::stream::SplitSink;
use futures_util::{SinkExt, StreamExt};
use serde_json::{json, Value};
use tokio::net::TcpStream;
use tokio::sync::oneshot;
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::WebSocketStream;

/// How long one DevTools command may take before the test fails.
const CALL_TIMEOUT: Duration = Duration::from_secs(30);

/// The first of `chromium`, `chromium-browser`, `google-chrome` on `PATH`.
pub fn find_chromium() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .flat_map(|name| std::env::split_paths(&path).map(move |dir| dir.join(name)))
        .find(|candidate| is_executable(candidate))
}

fn is_executable(path: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    std::fs::metadata(path).is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
}

type Sink = SplitSink<WebSocketStream<TcpStream>, Message>;
type Pending = Arc<Mutex<HashMap<u64, oneshot::Sender<Value>>>>;

/// What the reader task has seen of the page's events.
#[derive(Default)]
struct Seen {
    /// Console errors, failed assertions, uncaught exceptions, browser-side error entries.
    errors: Vec<String>,
    /// `Page.loadEventFired` events so far.
    loads: u64,
}

/// Headless chromium with one page, driven over the DevTools protocol.
pub struct Browser {
    child: Child,
    runtime: tokio::runtime::Runtime,
    sink: Arc<tokio::sync::Mutex<Sink>>,
    pending: Pending,
    seen: Arc<Mutex<Seen>>,
    next_id: AtomicU64,
    /// The flat-mode session of the page target.
    session: String,
    /// Chromium's stderr, for failure messages.
    stderr: Arc<Mutex<String>>,
    /// The profile; removed after chromium has been killed (fields drop in order, and
    /// `Drop::drop` kills chromium before any of them).
    _profile: tempfile::TempDir,
}

impl Browser {
    /// Starts `binary` headless on a fresh profile (1280×900 window), and attaches to a new
    /// page with the Runtime, Log and Page domains enabled.
    pub fn launch(binary: &Path) -> Browser {
        let profile = tempfile::tempdir().expect("a temp dir for chromium's profile");
        let mut command = Command::new(binary);
        command
            .args([
                "--headless=new",
                "--no-sandbox",
                "--disable-gpu",
                "--remote-debugging-port=0",
                "--no-first-run",
                "--no-default-browser-check",
            ])
            .arg(format!("--user-data-dir={}", profile.path().display()))
            .args(["--window-size=1280,900", "about:blank"])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        {
            use std::os::unix::process::CommandExt;
            // Its own process group, so that Drop kills its helpers with it.
            command.process_group(0);
            // And killed with the test's thread even when the test process dies without
            // unwinding (a CI timeout's SIGKILL), so it never outlives the test.
            #[cfg(target_os = "linux")]
            // SAFETY: prctl(2) only, between fork and exec.
            unsafe {
                command.pre_exec(|| {
                    libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
                    Ok(())
                });
            }
        }
        let mut child = command
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {}: {e}", binary.display()));

        // Its stderr: the DevTools address first, then drained (a full pipe would stall it).
        let stderr = Arc::new(Mutex::new(String::new()));
        let (address_tx, address_rx) = std::sync::mpsc::channel();
        {
            let pipe = child.stderr.take().expect("chromium's stderr");
            let stderr = stderr.clone();
            std::thread::spawn(move || {
                for line in BufReader::new(pipe).lines().map_while(Result::ok) {
                    if let Some(at) = line.find("DevTools listening on ws://") {
                        let url = line[at + "DevTools listening on ".len()..]
                            .trim()
                            .to_owned();
                        let _ = address_tx.send(url);
                    }
                    let mut all = stderr.lock().expect("stderr lock");
                    all.push_str(&line);
                    all.push('\n');
                }
            });
        }
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .expect("a tokio runtime for the DevTools client");
        let url = match address_rx.recv_timeout(Duration::from_secs(60)) {
            Ok(url) => url,
            Err(e) => {
                let _ = child.kill();
                let _ = child.wait();
                panic!(
                    "chromium printed no DevTools address ({e}); its stderr:\n{}",
                    stderr.lock().expect("stderr lock")
                );
            }
        };
        let host_port = url
            .strip_prefix("ws://")
            .and_then(|rest| rest.split('/').next())
            .unwrap_or_else(|| panic!("an odd DevTools address {url:?}"))
            .to_owned();
        let connected = runtime.block_on(async {
            let stream = TcpStream::connect(&host_port).await?;
            tokio_tungstenite::client_async(url.as_str(), stream)
                .await
                .map_err(std::io::Error::other)
        });
        let (ws, _) = match connected {
            Ok(ws) => ws,
            Err(e) => {
                let _ = child.kill();
                let _ = child.wait();
                panic!("cannot open chromium's DevTools socket {url}: {e}");
            }
        };
        let (sink, mut stream) = ws.split();
        let pending: Pending = Arc::default();
        let seen: Arc<Mutex<Seen>> = Arc::default();
        {
            let pending = pending.clone();
            let seen = seen.clone();
            runtime.spawn(async move {
                while let Some(Ok(message)) = stream.next().await {
                    let Ok(text) = message.to_text() else {
                        continue;
                    };
                    let Ok(value) = serde_json::from_str::<Value>(text) else {
                        continue;
                    };
                    if let Some(id) = value["id"].as_u64() {
                        let waiter = pending.lock().expect("pending lock").remove(&id);
                        if let Some(waiter) = waiter {
                            let _ = waiter.send(value);
                        }
                    } else {
                        event(&value, &mut seen.lock().expect("seen lock"));
                    }
                }
                // The socket closed: fail every call still waiting.
                pending.lock().expect("pending lock").clear();
            });
        }
        let mut browser = Browser {
            child,
            runtime,
            sink: Arc::new(tokio::sync::Mutex::new(sink)),
            pending,
            seen,
            next_id: AtomicU64::new(1),
            session: String::new(),
            stderr,
            _profile: profile,
        };
        let target = browser.browser_call("Target.createTarget", json!({ "url": "about:blank" }));
        let target_id = target["targetId"]
            .as_str()
            .expect("Target.createTarget's targetId")
            .to_owned();
        let attached = browser.browser_call(
            "Target.attachToTarget",
            json!({ "targetId": target_id, "flatten": true }),
        );
        browser.session = attached["sessionId"]
            .as_str()
            .expect("Target.attachToTarget's sessionId")
            .to_owned();
        for domain in ["Runtime.enable", "Log.enable", "Page.enable"] {
            browser.call(domain, json!({}));
        }
        browser
    }

    /// Sends one command (to the page's session, or to the browser with `session` None) and
    /// waits for its answer: its `result`, or its `error` as text.
    fn try_call_in(
        &self,
        session: Option<&str>,
        method: &str,
        params: Value,
    ) -> Result<Value, String> {
        let id = self.next_id.fetch_add(1, Ordering::Relaxed);
        let mut message = json!({ "id": id, "method": method, "params": params });
        if let Some(session) = session {
            message["sessionId"] = json!(session);
        }
        let (tx, rx) = oneshot::channel();
        self.pending.lock().expect("pending lock").insert(id, tx);
        let sink = self.sink.clone();
        let answer = self.runtime.block_on(async move {
            sink.lock()
                .await
                .send(Message::text(message.to_string()))
                .await
                .map_err(|e| format!("cannot send to chromium: {e}"))?;
            match tokio::time::timeout(CALL_TIMEOUT, rx).await {
                Ok(Ok(answer)) => Ok(answer),
                Ok(Err(_)) => Err("chromium's DevTools socket closed".to_owned()),
                Err(_) => Err(format!("no answer within {CALL_TIMEOUT:?}")),
            }
        });
        let answer = answer.map_err(|e| format!("{method}: {e}"))?;
        if let Some(error) = answer.get("error") {
            return Err(format!("{method}: {error}"));
        }
        Ok(answer["result"].clone())
    }

    fn call(&self, method: &str, params: Value) -> Value {
        let session = self.session.clone();
        self.try_call_in(Some(&session), method, params)
            .unwrap_or_else(|e| panic!("{e}; chromium's stderr:\n{}", self.stderr()))
    }

    fn browser_call(&self, method: &str, params: Value) -> Value {
        self.try_call_in(None, method, params)
            .unwrap_or_else(|e| panic!("{e}; chromium's stderr:\n{}", self.stderr()))
    }

    /// Chromium's stderr so far.
    pub fn stderr(&self) -> String {
        self.stderr.lock().expect("stderr lock").clone()
    }

    /// Every console error, failed console.assert, uncaught exception and browser-side error
    /// entry (a failed load, a CSP violation) so far; a missing favicon is not one.
    pub fn errors(&self) -> Vec<String> {
        self.seen.lock().expect("seen lock").errors.clone()
    }

    /// Opens `url` and waits (up to 30 s) for its load event.
    pub fn navigate(&self, url: &str) {
        let loads = self.seen.lock().expect("seen lock").loads;
        let result = self.call("Page.navigate", json!({ "url": url }));
        if let Some(error) = result["errorText"].as_str() {
            panic!("navigating to {url}: {error}");
        }
        let start = Instant::now();
        while self.seen.lock().expect("seen lock").loads <= loads {
            assert!(
                start.elapsed() < Duration::from_secs(30),
                "{url} did not finish loading within 30 s"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// The value of the JavaScript expression `js` (a promise is awaited), or its exception.
    pub fn try_eval(&self, js: &str) -> Result<Value, String> {
        let session = self.session.clone();
        let result = self.try_call_in(
            Some(&session),
            "Runtime.evaluate",
            json!({ "expression": js, "awaitPromise": true, "returnByValue": true }),
        )?;
        if let Some(details) = result.get("exceptionDetails") {
            let what = details["exception"]["description"]
                .as_str()
                .or(details["text"].as_str())
                .unwrap_or("an exception");
            return Err(format!("{js}: {what}"));
        }
        Ok(result["result"]["value"].clone())
    }

    /// The value of `js`; fails the test if it throws.
    pub fn eval(&self, js: &str) -> Value {
        self.try_eval(js).unwrap_or_else(|e| panic!("{e}"))
    }

    /// Evaluates `js` every 50 ms until its value is truthy, and returns that value; fails
    /// the test after `within`, naming `what` and the last value or exception.
    pub fn wait_for(&self, what: &str, js: &str, within: Duration) -> Value {
        let start = Instant::now();
        loop {
            let value = self.try_eval(js);
            if let Ok(v) = &value {
                if truthy(v) {
                    return v.clone();
                }
            }
            assert!(
                start.elapsed() < within,
                "waited {within:?} for {what} ({js}); last: {value:?}; page errors: {:?}",
                self.errors()
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// A real click: the mouse pressed and released at the centre of the element `selector`
    /// finds (scrolled into view), which must be the element found there. Returns the moment
    /// just before the release was sent, the earliest the page can have seen the click.
    pub fn click(&self, selector: &str) -> Instant {
        let selector_js = serde_json::to_string(selector).expect("a selector");
        let js = format!(
            r#"(() => {{
                const el = document.querySelector({selector_js});
                if (!el) return {{ missing: true }};
                el.scrollIntoView({{ block: "center", inline: "center" }});
                const r = el.getBoundingClientRect();
                const x = r.left + r.width / 2, y = r.top + r.height / 2;
                const hit = document.elementFromPoint(x, y);
                return {{ x, y, width: r.width, height: r.height,
                          hit: hit !== null && (hit === el || el.contains(hit)),
                          found: hit === null ? null : hit.outerHTML.slice(0, 200) }};
            }})()"#
        );
        let at = self.eval(&js);
        assert!(at["missing"].is_null(), "no element matches {selector}");
        assert!(
            at["width"].as_f64() > Some(0.0) && at["height"].as_f64() > Some(0.0),
            "{selector} is not drawn: {at}"
        );
        assert_eq!(
            at["hit"],
            json!(true),
            "something covers {selector} at its centre: {at}"
        );
        let (x, y) = (at["x"].clone(), at["y"].clone());
        self.call(
            "Input.dispatchMouseEvent",
            json!({ "type": "mouseMoved", "x": x, "y": y }),
        );
        self.call(
            "Input.dispatchMouseEvent",
            json!({ "type": "mousePressed", "x": x, "y": y, "button": "left", "buttons": 1, "clickCount": 1 }),
        );
        let released = Instant::now();
        self.call(
            "Input.dispatchMouseEvent",
            json!({ "type": "mouseReleased", "x": x, "y": y, "button": "left", "buttons": 0, "clickCount": 1 }),
        );
        released
    }

    /// The page as PNG bytes.
    pub fn try_screenshot_png(&self) -> Result<Vec<u8>, String> {
        let session = self.session.clone();
        let shot = self.try_call_in(
            Some(&session),
            "Page.captureScreenshot",
            json!({ "format": "png" }),
        )?;
        let data = shot["data"].as_str().ok_or("no screenshot data")?;
        base64::engine::general_purpose::STANDARD
            .decode(data)
            .map_err(|e| format!("the screenshot's base64: {e}"))
    }

    /// Saves the page as a PNG at `path` (its directory made).
    pub fn screenshot(&self, path: &Path) {
        let png = self
            .try_screenshot_png()
            .unwrap_or_else(|e| panic!("screenshot: {e}"));
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).expect("the screenshot's directory");
        }
        std::fs::write(path, png).unwrap_or_else(|e| panic!("writing {}: {e}", path.display()));
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        let group = self.child.id() as libc::pid_t;
        // SAFETY: kill(2) on the process group our child leads (process_group(0)).
        unsafe {
            libc::kill(-group, libc::SIGKILL);
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Records what an event says about the page's health.
fn event(value: &Value, seen: &mut Seen) {
    let params = &value["params"];
    match value["method"].as_str().unwrap_or_default() {
        "Page.loadEventFired" => seen.loads += 1,
        "Runtime.exceptionThrown" => {
            let details = &params["exceptionDetails"];
            let what = details["exception"]["description"]
                .as_str()
                .or(details["text"].as_str())
                .unwrap_or_default();
            seen.errors.push(format!(
                "uncaught exception at {}:{}: {what}",
                details["url"].as_str().unwrap_or("?"),
                details["lineNumber"]
            ));
        }
        "Runtime.consoleAPICalled" => {
            let kind = params["type"].as_str().unwrap_or_default();
            if kind == "error" || kind == "assert" {
                let args: Vec<String> = params["args"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .map(|a| match a.get("value") {
                        Some(Value::String(s)) => s.clone(),
                        Some(v) => v.to_string(),
                        None => a["description"].as_str().unwrap_or("?").to_owned(),
                    })
                    .collect();
                seen.errors
                    .push(format!("console.{kind}: {}", args.join(" ")));
            }
        }
        "Log.entryAdded" => {
            let entry = &params["entry"];
            let text = entry["text"].as_str().unwrap_or_default();
            let url = entry["url"].as_str().unwrap_or_default();
            if entry["level"] == "error" && !url.contains("favicon") && !text.contains("favicon") {
                seen.errors.push(format!(
                    "{} error: {text} {url}",
                    entry["source"].as_str().unwrap_or("log")
                ));
            }
        }
        "Inspector.targetCrashed" => seen.errors.push("the page crashed".to_owned()),
        _ => {}
    }
}

/// JavaScript's truthiness of a value returned by value (`undefined` arrives as null).
fn truthy(value: &Value) -> bool {
    match value {
        Value::Null => false,
        Value::Bool(b) => *b,
        Value::Number(n) => n.as_f64().is_some_and(|n| n != 0.0 && !n.is_nan()),
        Value::String(s) => !s.is_empty(),
        Value::Array(_) | Value::Object(_) => true,
    }
}
