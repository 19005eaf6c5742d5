//! `@mecha10/llm-command`: plain-language commands to robot actions, through a
//! chat-completions API.
//!
//! A command arrives on `command_in` (`/ai/command`) as `{"text": "drive forward a bit"}` (or
//! a bare JSON string, or a `{"message": ...}` such as a speaker's). The node asks the model
//! configured (`provider`, `llm_model`, `temperature`, `base_url`) for one JSON answer,
//! `{"reply": ..., "action": ...}`, where the action is a `move` (linear, angular,
//! duration_secs), a `stop`, a `behavior` (a file of `behaviors/`) or `none`. The action is
//! checked and clamped to the limits (the motor's `max_linear_vel` and `max_angular_vel`
//! when the project configures `@mecha10/motor`, else this node's), then done:
//!
//! - a move is sent every `1 / rate_hz` for its duration, then zero: through teleop's `llm`
//!   source on `/teleop/cmd` while teleop runs (its status was heard in the last 3 s) and
//!   straight on `/motor/cmd_vel` otherwise (`drive` chooses for good);
//! - a behavior is a `load` on `/behavior/control`.
//!
//! What was done, or why nothing was, goes out on `response_out` (`/ai/response`) as an
//! [`AiResponse`]. A network error, a timeout, an HTTP error, a refusal or an answer that is
//! not the format is an error there and no motion. Commands are taken one at a time, in
//! order; a motion goes on while the next command is asked. The API key is read from the
//! environment (`OPENAI_API_KEY`, or `api_key_env`) and appears in no log, status or error.

mod action;
mod client;
mod routes;
#[cfg(test)]
mod tests;

use std::path::Path;
use std::time::{Duration, Instant};

use mecha10_behavior_runtime::BehaviorControl;
use mecha10_core::bounded::{Hz, Interval, SpeedLimit, Temperature};
use mecha10_core::config::{resolve_node_config, Environment, NodeRef};
use mecha10_core::messages::{topics, TeleopCommand, Twist};
use mecha10_core::prelude::*;
use mecha10_core::{invalid_field, Clock};
use serde_json::Value;
use tokio::task::JoinHandle;

pub use self::action::LlmAction;
use self::action::{decide, excerpt, system_prompt, Limits};
use self::client::Client;
use self::routes::{Route, Routes, TeleopStatus};

/// Which API dialect and default endpoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Provider {
    /// OpenAI (`https://api.openai.com/v1`), key in `OPENAI_API_KEY`; with `base_url`, any
    /// OpenAI-compatible server (llama.cpp, vLLM, LM Studio).
    #[default]
    Openai,
    /// Ollama's OpenAI-compatible endpoint (`http://localhost:11434/v1`); no key.
    Ollama,
}

/// Where motion goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Drive {
    /// Through teleop while it runs, else to the motor.
    #[default]
    Auto,
    /// Always teleop's `llm` source on `/teleop/cmd`.
    Teleop,
    /// Always `/motor/cmd_vel`.
    Motor,
}

/// Config of llm-command (`configs/nodes/@mecha10/llm-command/config.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LlmCommandConfig {
    /// `openai` (default) or `ollama`.
    pub provider: Provider,
    /// The model's name at the provider; default `gpt-4o-mini`.
    pub llm_model: String,
    /// Sampling temperature, 0 to 2; default 0.7.
    pub temperature: Temperature,
    /// The API's root, up to before `/chat/completions`; default the provider's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub base_url: Option<String>,
    /// The environment variable holding the key; default `OPENAI_API_KEY` for `openai`,
    /// none for `ollama`. The key itself never goes in a file.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub api_key_env: Option<String>,
    /// Seconds a call may take, connecting included, 0.001 to 604800; default 30.
    pub timeout_secs: Interval,
    /// The longest answer asked for, 1 to 100000 tokens; default 300.
    pub max_tokens: u32,
    /// Top speed of a move, m/s, 0.001 to 100; default the motor's, else 0.5.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_linear_vel: Option<SpeedLimit>,
    /// Top turn rate of a move, rad/s, 0.001 to 100; default the motor's, else 1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_angular_vel: Option<SpeedLimit>,
    /// Longest move, seconds, 0.001 to 604800; default 10.
    pub max_duration_secs: Interval,
    /// `auto` (default), `teleop` or `motor`.
    pub drive: Drive,
    /// How often a move's velocity is sent, 0.001 to 1000 Hz; default 10.
    pub rate_hz: Hz,
    /// teleop's source that moves go out as; default `llm`.
    pub teleop_source: String,
    /// Where `behavior` actions are looked up, relative to the project; default `behaviors`.
    pub behaviors_dir: String,
    /// More for the system prompt (the robot's task, its surroundings); default none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub instructions: Option<String>,
    /// `publishes: response_out, cmd_vel, teleop_cmd, behavior_control` and `subscribes:
    /// command_in, teleop_status`, as every node's; a file names the ones it changes. The
    /// spec's flat `{ "command_in": ..., "response_out": ... }` reads the same.
    pub topics: TopicsConfig,
}

impl Default for LlmCommandConfig {
    fn default() -> Self {
        LlmCommandConfig {
            provider: Provider::Openai,
            llm_model: "gpt-4o-mini".into(),
            temperature: Temperature::literal(0.7),
            base_url: None,
            api_key_env: None,
            timeout_secs: Interval::literal(30.0),
            max_tokens: 300,
            max_linear_vel: None,
            max_angular_vel: None,
            max_duration_secs: Interval::literal(10.0),
            drive: Drive::Auto,
            rate_hz: Hz::literal(10.0),
            teleop_source: "llm".into(),
            behaviors_dir: "behaviors".into(),
            instructions: None,
            topics: default_topics(),
        }
    }
}

/// The defaults. The spec's file writes `command_in` and `response_out` flat
/// (`{"command_in": ..., "response_out": ...}`), entries a table reads in either direction;
/// laid over these, they keep the direction given here, so `mecha10 topology` draws either
/// form the same way round.
fn default_topics() -> TopicsConfig {
    TopicsConfig::new(
        &[
            ("response_out", topics::AI_RESPONSE),
            ("cmd_vel", topics::CMD_VEL),
            ("teleop_cmd", topics::TELEOP_CMD),
            ("behavior_control", topics::BEHAVIOR_CONTROL),
        ],
        &[
            ("command_in", topics::AI_COMMAND),
            ("teleop_status", topics::TELEOP_STATUS),
        ],
    )
}

/// The file `mecha10 add llm-command` writes: the spec's fields, a cheaper model in `dev`,
/// and `topics` in the `publishes`/`subscribes` form every other node's file has.
pub(crate) fn default_config_file() -> Value {
    let section = |model: &str, temperature: f64| {
        serde_json::json!({
            "provider": "openai",
            "llm_model": model,
            "temperature": temperature,
            "topics": {
                "publishes": [{ "response_out": topics::AI_RESPONSE }],
                "subscribes": [{ "command_in": topics::AI_COMMAND }],
            },
        })
    };
    serde_json::json!({
        "dev": section("gpt-4o-mini", 0.7),
        "production": section("gpt-4o", 0.5),
    })
}

impl LlmCommandConfig {
    fn base_url(&self) -> &str {
        match (&self.base_url, self.provider) {
            (Some(url), _) => url,
            (None, Provider::Openai) => "https://api.openai.com/v1",
            (None, Provider::Ollama) => "http://localhost:11434/v1",
        }
    }

    fn key_env(&self) -> Option<&str> {
        match (&self.api_key_env, self.provider) {
            (Some(name), _) => Some(name),
            (None, Provider::Openai) => Some("OPENAI_API_KEY"),
            (None, Provider::Ollama) => None,
        }
    }

    /// What decoding cannot see.
    fn check(&self) -> Result<()> {
        if self.llm_model.trim().is_empty() {
            return Err(invalid_field(
                "llm_model",
                "is empty; expected a model name such as `gpt-4o-mini`",
            )
            .into());
        }
        if let Some(url) = &self.base_url {
            if !(url.starts_with("http://") || url.starts_with("https://")) || url.len() < 10 {
                return Err(invalid_field(
                    "base_url",
                    format!("`{url}` is not an http:// or https:// URL (e.g. `http://localhost:11434/v1`)"),
                )
                .into());
            }
        }
        if !(1..=100_000).contains(&self.max_tokens) {
            return Err(invalid_field(
                "max_tokens",
                format!("expected 1 to 100000 tokens, found {}", self.max_tokens),
            )
            .into());
        }
        if let Some(name) = &self.api_key_env {
            if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                return Err(invalid_field(
                    "api_key_env",
                    format!("`{name}` is not an environment variable's name (the key itself belongs in the environment, never in a file)"),
                )
                .into());
            }
        }
        for (field, value) in [
            ("teleop_source", &self.teleop_source),
            ("behaviors_dir", &self.behaviors_dir),
        ] {
            if value.trim().is_empty() {
                return Err(invalid_field(field, "is empty").into());
            }
        }
        Ok(())
    }

    /// The limits in force: this config's, else the motor's config in `environment`, else
    /// 0.5 m/s and 1 rad/s. A motor config that does not decode is an error.
    fn limits(&self, root: &Path, environment: Environment) -> Result<Limits> {
        let motor = match (self.max_linear_vel, self.max_angular_vel) {
            (Some(_), Some(_)) => None,
            _ => motor_limits(root, environment)?,
        };
        let (motor_linear, motor_angular) = motor.unwrap_or((0.5, 1.0));
        Ok(Limits {
            max_linear_vel: self.max_linear_vel.map_or(motor_linear, SpeedLimit::get),
            max_angular_vel: self.max_angular_vel.map_or(motor_angular, SpeedLimit::get),
            max_duration_secs: self.max_duration_secs.get(),
        })
    }
}

/// `(max_linear_vel, max_angular_vel)` of `@mecha10/motor`'s config, read the way the motor
/// reads it; `None` when the project has no motor config.
fn motor_limits(root: &Path, environment: Environment) -> Result<Option<(f64, f64)>> {
    let node = NodeRef::parse("@mecha10/motor").map_err(anyhow::Error::msg)?;
    let Some(config) = resolve_node_config(root, &node, environment)? else {
        return Ok(None);
    };
    let motor: crate::motor::MotorConfig = config.decode()?;
    Ok(Some((
        motor.max_linear_vel.get(),
        motor.max_angular_vel.get(),
    )))
}

/// The `.json` files of `dir`, by name without the extension, sorted; none when there is no
/// such directory.
fn behavior_names(dir: &Path) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut names: Vec<String> = entries
        .filter_map(|e| e.ok())
        .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            Some(name.strip_suffix(".json")?.to_owned())
        })
        .collect();
    names.sort();
    names
}

/// What llm-command says of one command, on `response_out`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AiResponse {
    /// Seconds on the node's clock when the answer was handled.
    pub timestamp: f64,
    /// The command's text.
    pub command: String,
    /// Whether the model answered in the format and the action was taken.
    pub ok: bool,
    /// The model's words for the user.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reply: Option<String>,
    /// The action as done: after clamping.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub action: Option<LlmAction>,
    /// What was changed to keep the action within the limits.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
    /// Why nothing was done.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Where a move went: the topic of `teleop_cmd` (`/teleop/cmd`) or of `cmd_vel`
    /// (`/motor/cmd_vel`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drove_on: Option<String>,
    /// Milliseconds the model took.
    pub latency_ms: f64,
}

/// The text of a command message: `{"text": ...}`, `{"message": ...}` or a bare string.
fn command_text(message: &Value) -> Option<String> {
    let text = match message {
        Value::String(text) => text,
        Value::Object(fields) => fields
            .get("text")
            .or_else(|| fields.get("message"))?
            .as_str()?,
        _ => return None,
    };
    (!text.trim().is_empty()).then(|| text.to_owned())
}

/// A move being done.
#[derive(Debug, Clone, PartialEq)]
struct Motion {
    twist: Twist,
    until: Duration,
    next: Duration,
    route: Route,
}

/// How long teleop counts as running after its last status.
const TELEOP_SEEN_FOR: Duration = Duration::from_secs(3);

/// Turns commands into actions with a language model.
#[derive(Debug, Node)]
#[node(name = "llm-command")]
pub struct LlmCommand {
    config: LlmCommandConfig,
    limits: Limits,
    client: Client,
    /// Why calls cannot be made (no key), said per command.
    unusable: Option<String>,
    behaviors_dir: std::path::PathBuf,
}

impl crate::framework::FrameworkNodeImpl for LlmCommand {
    const DESCRIPTION: &'static str =
        "turns plain-language commands on /ai/command into moves, stops and behaviors with a chat-completions LLM; /ai/response out";

    fn config_file() -> serde_json::Value {
        default_config_file()
    }

    fn preflight(root: &Path, environment: Environment, config: &Self::Config) -> Result<()> {
        config.check()?;
        config.limits(root, environment)?;
        Ok(())
    }
}

#[async_trait]
impl NodeImpl for LlmCommand {
    type Config = LlmCommandConfig;

    async fn init(config: Self::Config) -> Result<Self> {
        config.check()?;
        let root = crate::project_root();
        let limits = config.limits(&root, Environment::from_env()?)?;
        let mut unusable = None;
        let key = match config.key_env() {
            Some(name) => match std::env::var(name) {
                Ok(key) if !key.trim().is_empty() => Some(key.trim().to_owned()),
                _ if config.base_url.is_none() => {
                    let why = format!("no API key: set {name} in the environment `mecha10 dev` (or the robot) runs in");
                    tracing::warn!("{why}; every command will be answered with this error");
                    unusable = Some(why);
                    None
                }
                _ => None,
            },
            None => None,
        };
        let client = Client::new(
            config.base_url(),
            key,
            config.llm_model.clone(),
            config.temperature.get(),
            config.max_tokens,
            config.timeout_secs.duration(),
        );
        let behaviors_dir = root.join(&config.behaviors_dir);
        Ok(LlmCommand {
            config,
            limits,
            client,
            unusable,
            behaviors_dir,
        })
    }

    fn default_topics() -> TopicsConfig {
        default_topics()
    }

    async fn run(self, ctx: Context) -> Result<()> {
        let routes = Routes::of(ctx.topics(), &default_topics())?;
        let mut teleop_status =
            TeleopStatus::open(&ctx, &routes, self.config.drive == Drive::Auto).await?;
        tracing::info!(
            "asking `{}` at {} (limits {} m/s, {} rad/s, {} s)",
            self.config.llm_model,
            self.client.url(),
            self.limits.max_linear_vel,
            self.limits.max_angular_vel,
            self.limits.max_duration_secs,
        );
        let clock = ctx.clock().clone();
        let period = self.config.rate_hz.period();
        let mut teleop_seen: Option<Duration> = None;
        let mut motion: Option<Motion> = None;
        let mut pending: Option<Pending> = None;
        loop {
            let wake = motion.as_ref().map(|m| m.next.min(m.until));
            tokio::select! {
                biased;
                answer = finish(pending.as_mut()), if pending.is_some() => {
                    let Some(asked) = pending.take() else { continue };
                    let now = clock.now();
                    let response = self.settle(&asked, answer, now, teleop_seen, &mut motion, &routes);
                    if let Some(LlmAction::Behavior { name }) = &response.action {
                        ctx.publish_on(&routes.behavior_control, &BehaviorControl::Load { behavior: name.clone() }).await?;
                    }
                    if let Some(m) = motion.as_mut().filter(|m| m.next <= now) {
                        m.next = now + period;
                        self.send(&ctx, m.route, m.twist, &routes).await?;
                    }
                    if let Some(stopped) = self.stopped_route(&response, teleop_seen, now, &routes) {
                        self.send(&ctx, stopped, Twist::ZERO, &routes).await?;
                    }
                    log_response(&response);
                    ctx.publish("response_out", &response).await?;
                }
                message = ctx.recv::<Value>("command_in"), if pending.is_none() => {
                    match message {
                        Ok(Some(message)) => match command_text(&message) {
                            Some(text) => pending = Some(self.ask(text)),
                            None => {
                                let response = AiResponse {
                                    timestamp: clock.now().as_secs_f64(),
                                    command: excerpt(&message.to_string(), 200),
                                    ok: false,
                                    reply: None,
                                    action: None,
                                    notes: Vec::new(),
                                    error: Some(r#"a command is {"text": "..."} or a JSON string"#.into()),
                                    drove_on: None,
                                    latency_ms: 0.0,
                                };
                                ctx.publish("response_out", &response).await?;
                            }
                        },
                        Ok(None) => return Ok(()),
                        Err(e) => tracing::warn!("ignored a command that is not JSON: {e}"),
                    }
                }
                Some(_) = next_status(teleop_status.as_mut(), &ctx), if teleop_status.is_some() => {
                    teleop_seen = Some(clock.now());
                }
                _ = sleep_until(&clock, wake), if wake.is_some() => {
                    let now = clock.now();
                    if let Some(m) = motion.as_mut() {
                        if now >= m.until {
                            let route = m.route;
                            motion = None;
                            self.send(&ctx, route, Twist::ZERO, &routes).await?;
                        } else if now >= m.next {
                            m.next = now + period;
                            self.send(&ctx, m.route, m.twist, &routes).await?;
                        }
                    }
                }
            }
        }
    }
}

/// A question on its way.
struct Pending {
    command: String,
    asked_at: Instant,
    answer: JoinHandle<Result<String, String>>,
}

impl LlmCommand {
    fn ask(&self, command: String) -> Pending {
        tracing::info!("command: {}", excerpt(&command, 200));
        let asked_at = Instant::now();
        let answer = match &self.unusable {
            Some(why) => {
                let why = why.clone();
                tokio::spawn(async move { Err(why) })
            }
            None => {
                let client = self.client.clone();
                let system = system_prompt(
                    &self.limits,
                    &behavior_names(&self.behaviors_dir),
                    self.config.instructions.as_deref(),
                );
                let user = command.clone();
                tokio::task::spawn_blocking(move || client.complete(&system, &user))
            }
        };
        Pending {
            command,
            asked_at,
            answer,
        }
    }

    /// The response to an answer; starts or stops `motion` for it.
    fn settle(
        &self,
        asked: &Pending,
        answer: Result<String, String>,
        now: Duration,
        teleop_seen: Option<Duration>,
        motion: &mut Option<Motion>,
        routes: &Routes,
    ) -> AiResponse {
        let mut response = AiResponse {
            timestamp: now.as_secs_f64(),
            command: asked.command.clone(),
            ok: false,
            reply: None,
            action: None,
            notes: Vec::new(),
            error: None,
            drove_on: None,
            latency_ms: asked.asked_at.elapsed().as_secs_f64() * 1000.0,
        };
        let decided = answer
            .and_then(|text| decide(&text, &self.limits, &behavior_names(&self.behaviors_dir)));
        match decided {
            Err(e) => response.error = Some(e),
            Ok(decided) => {
                response.ok = true;
                response.reply = decided.reply;
                response.notes = decided.notes;
                match &decided.action {
                    LlmAction::Move {
                        linear,
                        angular,
                        duration_secs,
                    } => {
                        let route = self.route(teleop_seen, now);
                        response.drove_on = Some(routes.topic(route).to_string());
                        *motion = Some(Motion {
                            twist: Twist {
                                linear: *linear,
                                angular: *angular,
                            },
                            until: now + Duration::from_secs_f64(*duration_secs),
                            next: now,
                            route,
                        });
                    }
                    LlmAction::Stop | LlmAction::Behavior { .. } => {
                        if let Some(m) = motion.take() {
                            response.drove_on = Some(routes.topic(m.route).to_string());
                        }
                    }
                    LlmAction::None => {}
                }
                response.action = Some(decided.action);
            }
        }
        response
    }

    /// Where a stop for `response` goes, if it needs one.
    fn stopped_route(
        &self,
        response: &AiResponse,
        teleop_seen: Option<Duration>,
        now: Duration,
        routes: &Routes,
    ) -> Option<Route> {
        match response.action {
            Some(LlmAction::Stop) | Some(LlmAction::Behavior { .. }) => {
                Some(match response.drove_on.as_deref() {
                    Some(topic) => routes.route_of(topic).unwrap_or(Route::Motor),
                    None => self.route(teleop_seen, now),
                })
            }
            _ => None,
        }
    }

    fn route(&self, teleop_seen: Option<Duration>, now: Duration) -> Route {
        match self.config.drive {
            Drive::Teleop => Route::Teleop,
            Drive::Motor => Route::Motor,
            Drive::Auto => match teleop_seen {
                Some(seen) if now.saturating_sub(seen) <= TELEOP_SEEN_FOR => Route::Teleop,
                _ => Route::Motor,
            },
        }
    }

    async fn send(&self, ctx: &Context, route: Route, twist: Twist, routes: &Routes) -> Result<()> {
        let topic = routes.topic(route);
        match route {
            Route::Motor => ctx.publish_on(topic, &twist).await?,
            Route::Teleop => {
                let command = TeleopCommand {
                    source: self.config.teleop_source.clone(),
                    linear: twist.linear,
                    angular: twist.angular,
                };
                ctx.publish_on(topic, &command).await?
            }
        }
        Ok(())
    }
}

fn log_response(response: &AiResponse) {
    match (&response.error, &response.action) {
        (Some(e), _) => {
            tracing::warn!("command `{}` not done: {e}", excerpt(&response.command, 80))
        }
        (None, Some(action)) => tracing::info!(
            "answered in {:.0} ms: {}{}",
            response.latency_ms,
            serde_json::to_string(action).unwrap_or_default(),
            if response.notes.is_empty() {
                String::new()
            } else {
                format!(" ({})", response.notes.join("; "))
            }
        ),
        (None, None) => {}
    }
}

async fn finish(pending: Option<&mut Pending>) -> Result<String, String> {
    match pending {
        Some(p) => match (&mut p.answer).await {
            Ok(answer) => answer,
            Err(e) => Err(format!("the call to the model failed inside the node: {e}")),
        },
        None => std::future::pending().await,
    }
}

async fn next_status(status: Option<&mut TeleopStatus>, ctx: &Context) -> Option<()> {
    match status {
        Some(status) => status.next(ctx).await,
        None => std::future::pending().await,
    }
}

async fn sleep_until(clock: &Clock, wake: Option<Duration>) {
    match wake {
        Some(at) => clock.sleep_until(at).await,
        None => std::future::pending().await,
    }
}
