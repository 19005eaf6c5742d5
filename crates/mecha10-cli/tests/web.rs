//! The live web view end to end, in a real browser: `mecha10 dev --mode simulation
//! --web-port 0` on the template's project, its page in headless chromium over the DevTools
//! protocol (tests/support/cdp.rs). The page connects without a console error, lists the
//! session's nodes, colours the behavior tree as it ticks, draws the rover moving and shows
//! the camera; a real click on the e-stop stops the rover within 0.5 s, as `mecha10 topics
//! echo /odom` sees it on the bus. With plain TCP requests: a foreign `Origin` or `Host` is
//! refused, and a listener beyond loopback wants its token.
//!
//! Chromium is looked for as `chromium`, `chromium-browser` or `google-chrome`; without one
//! the browser test says so and passes, except in CI (`CI` set), whose `.ci/run` installs it.
//! The screenshot goes to `target/web-view-artifacts/web-view.png` (`web-view-failure.png`
//! when the test fails with the page open).

#[path = "support/cdp.rs"]
mod cdp;
#[path = "support/running.rs"]
mod running;
mod support;

use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use running::Running;
use serde_json::Value;
use support::TestProject;

/// The tests take turns: a simulation, its page in chromium, and a second session would
/// compete for the machine's cores, and the e-stop's 0.5 s is a timing.
static ONE_SESSION_AT_A_TIME: Mutex<()> = Mutex::new(());

fn turn() -> std::sync::MutexGuard<'static, ()> {
    ONE_SESSION_AT_A_TIME
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Where the web view is served, from the line `mecha10 dev` prints.
#[derive(Debug, Clone)]
struct Served {
    url: String,
    port: u16,
    token: Option<String>,
}

impl Served {
    /// `path` with the token's query, when there is a token.
    fn with_token(&self, path: &str) -> String {
        match &self.token {
            Some(token) => format!("{path}?token={token}"),
            None => path.to_owned(),
        }
    }
}

/// `mecha10 dev <args>` in `project`, once it has printed where its web view is (the first
/// `http://` of the line with `web view at`, up to whitespace).
fn dev(project: &TestProject, args: &[&str]) -> (Running, Served) {
    let mut command = support::mecha10(&project.root);
    command.arg("dev").args(args);
    let mut dev = Running::spawn("mecha10 dev", &mut command);
    let start = Instant::now();
    let url = loop {
        let stderr = dev.stderr();
        let line = stderr
            .lines()
            .find(|l| l.contains("web view at"))
            .and_then(|l| l.find("http://").map(|at| &l[at..]))
            .map(|from| {
                from.split_whitespace()
                    .next()
                    .unwrap_or_default()
                    .to_owned()
            });
        if let Some(url) = line {
            break url;
        }
        if let Some(status) = dev.exited() {
            panic!(
                "mecha10 dev exited ({status}) before serving its web view:\n{}",
                dev.output()
            );
        }
        assert!(
            start.elapsed() < Duration::from_secs(90),
            "mecha10 dev printed no `web view at http://...` within 90 s:\n{}",
            dev.output()
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    let rest = url.strip_prefix("http://").expect("an http URL");
    let (authority, path) = rest.split_once('/').unwrap_or((rest, ""));
    let port = authority
        .rsplit_once(':')
        .and_then(|(_, port)| port.parse().ok())
        .unwrap_or_else(|| panic!("no port in the printed URL {url}"));
    let token = path
        .split_once('?')
        .map(|(_, query)| query)
        .into_iter()
        .flat_map(|q| q.split('&'))
        .find_map(|pair| pair.strip_prefix("token="))
        .map(str::to_owned);
    eprintln!("web view at {url}");
    (dev, Served { url, port, token })
}

/// One HTTP answer's status and head (for a 101, the connection is left at the end of the
/// head).
#[derive(Debug)]
struct Answer {
    status: u16,
    head: String,
}

impl Answer {
    fn header(&self, name: &str) -> Vec<String> {
        self.head
            .lines()
            .skip(1)
            .filter_map(|l| l.split_once(':'))
            .filter(|(n, _)| n.trim().eq_ignore_ascii_case(name))
            .map(|(_, v)| v.trim().to_owned())
            .collect()
    }
}

/// Sends a hand-written HTTP/1.1 request to 127.0.0.1:`port` and reads the answer's head.
fn request(port: u16, request: &str) -> Answer {
    let address = std::net::SocketAddr::from(([127, 0, 0, 1], port));
    let mut stream = TcpStream::connect_timeout(&address, Duration::from_secs(10))
        .unwrap_or_else(|e| panic!("cannot connect to the web view at {address}: {e}"));
    stream
        .set_read_timeout(Some(Duration::from_secs(15)))
        .expect("a read timeout");
    stream
        .write_all(request.as_bytes())
        .expect("send the request");
    let mut head = Vec::new();
    let mut byte = [0u8; 1];
    while !head.ends_with(b"\r\n\r\n") {
        match stream.read(&mut byte) {
            Ok(0) => break,
            Ok(_) => head.push(byte[0]),
            Err(e) => panic!(
                "reading the answer to {request:?}: {e}; so far: {:?}",
                String::from_utf8_lossy(&head)
            ),
        }
    }
    let head = String::from_utf8_lossy(&head).into_owned();
    let status = head
        .split_whitespace()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no status line in the answer to {request:?}: {head:?}"));
    Answer { status, head }
}

/// `GET path` with `Host: host` and the `extra` header lines (each ending in `\r\n`).
fn get(port: u16, path: &str, host: &str, extra: &str) -> Answer {
    request(
        port,
        &format!("GET {path} HTTP/1.1\r\nHost: {host}\r\n{extra}Connection: close\r\n\r\n"),
    )
}

/// The WebSocket key of RFC 6455's example, and the accept value it must get.
const WS_KEY: &str = "dGhlIHNhbXBsZSBub25jZQ==";
const WS_ACCEPT: &str = "s3pPLMBiTxaQ9kYGzzhZRbK+xOo=";

/// A WebSocket upgrade of `path` on 127.0.0.1:`port`, with the `extra` header lines.
fn upgrade(port: u16, path: &str, extra: &str) -> Answer {
    request(
        port,
        &format!(
            "GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n\
             Connection: Upgrade\r\nSec-WebSocket-Key: {WS_KEY}\r\nSec-WebSocket-Version: 13\r\n\
             {extra}\r\n"
        ),
    )
}

fn assert_upgraded(answer: &Answer, what: &str) {
    assert_eq!(answer.status, 101, "{what}:\n{}", answer.head);
    assert_eq!(
        answer.header("sec-websocket-accept"),
        [WS_ACCEPT],
        "{what}: the accept key:\n{}",
        answer.head
    );
}

fn assert_refused(answer: &Answer, allowed: &[u16], what: &str) {
    assert!(
        allowed.contains(&answer.status),
        "{what}: expected {allowed:?}, got:\n{}",
        answer.head
    );
}

/// The workspace's target directory (`CARGO_TARGET_DIR`, relative to the workspace, or
/// `target`).
fn target_dir() -> PathBuf {
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    match std::env::var_os("CARGO_TARGET_DIR") {
        Some(dir) if !dir.is_empty() => workspace.join(dir),
        _ => workspace.join("target"),
    }
}

/// Chromium, or None (the test is skipped) outside CI.
fn chromium() -> Option<PathBuf> {
    let found = cdp::find_chromium();
    if found.is_none() {
        assert!(
            std::env::var_os("CI").is_none(),
            "chromium is missing (none of chromium, chromium-browser, google-chrome on PATH); \
             .ci/run installs it"
        );
        eprintln!("SKIPPED: the web view's browser test needs chromium (apt-get install chromium)");
    }
    found
}

/// Saves a screenshot of the page when the test fails while it is open.
struct ScreenshotOnFailure<'a>(&'a cdp::Browser);

impl Drop for ScreenshotOnFailure<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            let path = target_dir().join("web-view-artifacts/web-view-failure.png");
            let saved = self.0.try_screenshot_png().and_then(|png| {
                std::fs::create_dir_all(path.parent().expect("a parent"))
                    .and_then(|()| std::fs::write(&path, png))
                    .map_err(|e| e.to_string())
            });
            match saved {
                Ok(()) => eprintln!("the page when the test failed: {}", path.display()),
                Err(e) => eprintln!("no screenshot of the failure: {e}"),
            }
            eprintln!("page errors: {:?}", self.0.errors());
        }
    }
}

/// One `/odom` as `mecha10 topics echo --json` printed it: when the bridge published it
/// (the envelope's wall-clock `timestamp_ns`) and when its line reached the test.
#[derive(Debug, Clone, Copy)]
struct Odom {
    published_ns: u64,
    arrived: Instant,
    linear: f64,
    angular: f64,
}

impl Odom {
    fn still(&self) -> bool {
        self.linear.abs() < 0.01 && self.angular.abs() < 0.01
    }

    fn moving(&self) -> bool {
        self.linear.abs() > 0.05 || self.angular.abs() > 0.05
    }
}

/// Nanoseconds since the UNIX epoch, the clock of the bus's envelopes.
fn wall_clock_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .expect("a clock after 1970")
        .as_nanos() as u64
}

/// The arena canvas's `data-pose`, as x and y.
fn pose(browser: &cdp::Browser) -> Option<(f64, f64)> {
    let pose = browser.eval(r#"document.querySelector("canvas#arena")?.dataset.pose ?? null"#);
    let mut parts = pose.as_str()?.split(',').map(|p| p.trim().parse::<f64>());
    Some((parts.next()?.ok()?, parts.next()?.ok()?))
}

/// `#tree-ticks`' count.
const TREE_TICKS: &str = r##"(() => {
    const t = document.querySelector("#tree-ticks");
    const digits = t ? t.textContent.replace(/[^0-9]/g, "") : "";
    return digits === "" ? null : Number(digits);
})()"##;

/// Every tree node's `data-status`, by `data-bt-id`.
const TREE_STATUSES: &str = r##"Object.fromEntries(
    [...document.querySelectorAll("#tree [data-bt-id]")]
        .map(e => [e.dataset.btId, e.dataset.status ?? null]))"##;

#[test]
fn the_page_shows_the_simulation_live_and_its_e_stop_stops_the_rover() {
    let Some(chromium) = chromium() else {
        return;
    };
    let _turn = turn();
    let started = Instant::now();
    // Not last time's.
    let _ = std::fs::remove_file(target_dir().join("web-view-artifacts/web-view-failure.png"));
    let project = TestProject::init("robot");
    // The template's simulation runs `idle_wander`, one `wander` node that is `running` on
    // every tick: its colour never changes. `patrol_simple` is a sequence of moves and
    // timers whose nodes go running, success and back, and it keeps the rover moving but for
    // its half-second pauses.
    let executor = "configs/nodes/@mecha10/behavior-executor/config.json";
    let mut config: Value = serde_json::from_str(&project.read(executor)).expect("json");
    for environment in ["dev", "production"] {
        config[environment]["behavior_name"] = "patrol_simple".into();
    }
    project.write(executor, &config.to_string());

    let (dev, served) = dev(
        &project,
        &[
            "--mode",
            "simulation",
            "--headless",
            "--web-port",
            "0",
            "--for",
            "300",
        ],
    );
    let browser = cdp::Browser::launch(&chromium);
    let _shot = ScreenshotOnFailure(&browser);
    let long = Duration::from_secs(60);
    let fail = |what: &str| -> String {
        format!(
            "{what}\npage errors: {:?}\n{}",
            browser.errors(),
            dev.output()
        )
    };

    browser.navigate(&served.url);
    browser.wait_for(
        "the page's WebSocket open",
        r#"document.body.dataset.connected === "1""#,
        Duration::from_secs(30),
    );
    // The session may still be starting its nodes when the page connects: the table follows.
    for node in ["simulation-bridge", "behavior-executor"] {
        browser.wait_for(
            &format!("{node} running in the node table"),
            &format!(
                r#"document.querySelector('#nodes tbody tr[data-node="{node}"]')?.dataset.state === "running""#
            ),
            long,
        );
        // And its name can be read: a cell of its own, not squeezed to nothing (at 1280 px
        // a long name may end in an ellipsis).
        let name = browser.eval(&format!(
            r#"(() => {{
                const row = document.querySelector('#nodes tbody tr[data-node="{node}"]');
                const cell = [...row.querySelectorAll("*")]
                    .find(e => e.children.length === 0 && e.textContent.trim() === "{node}");
                return cell ? cell.getBoundingClientRect().width : null;
            }})()"#
        ));
        assert!(
            name.as_f64() > Some(40.0),
            "{}",
            fail(&format!(
                "{node}'s row does not show its name (its cell is {name} px wide)"
            ))
        );
    }
    eprintln!(
        "[{:?}] the page lists both nodes running",
        started.elapsed()
    );

    // The tree: its nodes' colours change as it ticks, and the tick count grows.
    browser.wait_for(
        "the tree drawn and ticking",
        &format!(
            r##"document.querySelectorAll("#tree [data-bt-id]").length > 1 && ({TREE_TICKS}) > 0"##
        ),
        long,
    );
    let first_ticks = browser.eval(TREE_TICKS).as_f64().expect("a tick count");
    let first = browser.eval(TREE_STATUSES);
    let mut snapshots = vec![first.clone()];
    let mut statuses = std::collections::BTreeSet::new();
    let watch = Instant::now();
    loop {
        let now = browser.eval(TREE_STATUSES);
        for status in now.as_object().expect("an object").values() {
            statuses.insert(status.as_str().unwrap_or("(none)").to_owned());
        }
        if !snapshots.contains(&now) {
            snapshots.push(now);
        }
        let ticks = browser.eval(TREE_TICKS).as_f64().unwrap_or(0.0);
        if snapshots.len() >= 3 && ticks > first_ticks {
            break;
        }
        assert!(
            watch.elapsed() < Duration::from_secs(20),
            "{}",
            fail(&format!(
                "the tree's colours did not change over 20 s (ticks {first_ticks} then {ticks}): \
                 {snapshots:?}"
            ))
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let known = ["running", "success", "failure", "idle"];
    assert!(
        statuses.iter().all(|s| known.contains(&s.as_str())),
        "{}",
        fail(&format!("a data-status outside {known:?}: {statuses:?}"))
    );
    assert!(
        statuses.contains("running"),
        "{}",
        fail(&format!("no tree node was ever running: {snapshots:?}"))
    );
    eprintln!(
        "[{:?}] the tree's statuses changed: {} states seen, {statuses:?}",
        started.elapsed(),
        snapshots.len()
    );

    // The rover, drawn where /sim/state says, moves.
    browser.wait_for(
        "the arena's data-pose",
        r#"/^-?[0-9.]+,-?[0-9.]+,-?[0-9.]+$/.test(document.querySelector("canvas#arena")?.dataset.pose ?? "")"#,
        long,
    );
    let from = pose(&browser).expect("a pose");
    let watch = Instant::now();
    let to = loop {
        let to = pose(&browser).expect("a pose");
        if (to.0 - from.0).hypot(to.1 - from.1) > 0.05 {
            break to;
        }
        assert!(
            watch.elapsed() < Duration::from_secs(20),
            "{}",
            fail(&format!(
                "the drawn rover stayed at {from:?} (now {to:?}) for 20 s"
            ))
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    eprintln!(
        "[{:?}] the drawn rover moved from {from:?} to {to:?}",
        started.elapsed()
    );

    // The camera.
    browser.wait_for(
        "camera frames shown",
        r#"(() => { const c = document.querySelector("img#camera");
                    return c !== null && c.complete && c.naturalWidth > 0
                        && Number(c.dataset.frames) >= 2; })()"#,
        long,
    );
    eprintln!("[{:?}] the camera shows frames", started.elapsed());

    // The e-stop, as the bus sees it: /odom's velocities from a `topics echo` of our own.
    let odom: Arc<Mutex<Vec<Odom>>> = Arc::default();
    let mut echo_command = support::mecha10(&project.root);
    echo_command.args(["topics", "echo", "/odom", "--json"]);
    let echo = {
        let odom = odom.clone();
        Running::spawn_with(
            "mecha10 topics echo /odom",
            &mut echo_command,
            move |line| {
                let arrived = Instant::now();
                let Ok(message) = serde_json::from_str::<Value>(line) else {
                    return;
                };
                let data = &message["data"];
                if let (Some(published_ns), Some(linear), Some(angular)) = (
                    message["timestamp_ns"].as_u64(),
                    data["linear_vel"].as_f64(),
                    data["angular_vel"].as_f64(),
                ) {
                    odom.lock().expect("odom lock").push(Odom {
                        published_ns,
                        arrived,
                        linear,
                        angular,
                    });
                }
            },
        )
    };
    // Clicked while the rover is moving, as the last /odom (arrived within 100 ms) says.
    let watch = Instant::now();
    loop {
        let last = odom.lock().expect("odom lock").last().copied();
        if last.is_some_and(|o| o.moving() && o.arrived.elapsed() < Duration::from_millis(100)) {
            break;
        }
        assert!(
            watch.elapsed() < long,
            "{}\n{}",
            fail(&format!("no moving /odom within 60 s; last {last:?}")),
            echo.output()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    let clicked = browser.click("button#estop");
    // The click on the bus's clock: the wall clock, as the envelopes' timestamps are.
    let clicked_ns = wall_clock_ns() - clicked.elapsed().as_nanos() as u64;
    // Seconds from the click to an /odom's publication.
    let since = |o: &Odom| (o.published_ns as f64 - clicked_ns as f64) / 1e9;
    // Stopped 0.5 s after the click, and still for 1.5 s more: longer than any of the
    // patrol's own pauses (a 0.5 s timer), so that one cannot pass for the e-stop.
    let (settle, hold) = (0.5, 1.5);
    // Waiting for the measurement: /odom published until 2 s after the click.
    let watch = Instant::now();
    while odom
        .lock()
        .expect("odom lock")
        .last()
        .is_none_or(|o| since(o) < settle + hold)
    {
        assert!(
            watch.elapsed() < Duration::from_secs(20),
            "{}\n{}",
            fail("/odom stopped arriving after the e-stop"),
            echo.output()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let samples = odom.lock().expect("odom lock").clone();
    let show = |o: &Odom| {
        format!(
            "{:+.0} ms {:.3}/{:.3}",
            since(o) * 1000.0,
            o.linear,
            o.angular
        )
    };
    let around: Vec<String> = samples
        .iter()
        .filter(|o| since(o) >= -0.3)
        .map(show)
        .collect();
    let moving_before = samples
        .iter()
        .any(|o| (-0.2..0.0).contains(&since(o)) && o.moving());
    assert!(
        moving_before,
        "{}",
        fail(&format!(
            "the rover was not moving in the 200 ms before the e-stop's click (ms from the \
             click, linear/angular): {around:#?}"
        ))
    );
    let after: Vec<&Odom> = samples.iter().filter(|o| since(o) >= settle).collect();
    let moving: Vec<String> = after
        .iter()
        .filter(|o| !o.still())
        .take(20)
        .map(|o| show(o))
        .collect();
    assert!(
        moving.is_empty(),
        "{}",
        fail(&format!(
            "the rover still moved more than 0.5 s after the e-stop's click (|linear_vel| or \
             |angular_vel| >= 0.01): {moving:?}\n/odom from 300 ms before the click (ms from \
             the click, linear/angular): {around:#?}"
        ))
    );
    // 50 Hz for 1.5 s: far more than a handful.
    assert!(
        after.len() >= 20,
        "{}",
        fail(&format!(
            "too few /odom after the e-stop to judge: {around:#?}"
        ))
    );
    let stopped_at = samples
        .iter()
        .rposition(|o| !o.still())
        .and_then(|i| samples.get(i + 1))
        .map(|o| format!("{:+.0} ms", since(o) * 1000.0))
        .unwrap_or_default();
    let stopping: Vec<String> = samples
        .iter()
        .filter(|o| (0.0..settle).contains(&since(o)))
        .map(show)
        .collect();
    let latest = samples
        .iter()
        .map(|o| {
            let arrived_ns = wall_clock_ns() - o.arrived.elapsed().as_nanos() as u64;
            arrived_ns.saturating_sub(o.published_ns) as f64 / 1e6
        })
        .fold(0.0, f64::max);
    eprintln!(
        "[{:?}] the e-stop: /odom still from {stopped_at} after the click, for {} messages \
         (the slowest reached the test {latest:.1} ms after its publication); linear/angular \
         in the first 0.5 s: {}",
        started.elapsed(),
        after.len(),
        stopping.join(", ")
    );
    // `topics echo` stops on SIGINT, wherever in its loop the signal lands.
    echo.stop();

    let shot = target_dir().join("web-view-artifacts/web-view.png");
    browser.screenshot(&shot);
    let png = std::fs::read(&shot).expect("the screenshot");
    assert!(
        png.len() > 24 && png.starts_with(b"\x89PNG\r\n\x1a\n"),
        "not a PNG: {}",
        shot.display()
    );
    let width = u32::from_be_bytes(png[16..20].try_into().expect("4 bytes"));
    assert_eq!(width, 1280, "the screenshot's width");
    eprintln!("screenshot: {}", shot.display());

    // Security, with plain requests. With the right token (if any), so that what refuses
    // is the header.
    let port = served.port;
    let here = format!("127.0.0.1:{port}");
    let page = served.with_token("/");
    let ws = served.with_token("/ws");
    let ok = get(port, &page, &here, "");
    assert_eq!(ok.status, 200, "GET {page}:\n{}", ok.head);
    let evil_origin = "Origin: http://evil.example\r\n";
    assert_refused(
        &get(port, &page, &here, evil_origin),
        &[403],
        "GET / from another site's page",
    );
    assert_upgraded(
        &upgrade(port, &ws, &format!("Origin: http://{here}\r\n")),
        "the page's own WebSocket upgrade",
    );
    assert_refused(
        &upgrade(port, &ws, evil_origin),
        &[403],
        "a WebSocket upgrade from another site's page",
    );
    assert_refused(
        &get(port, &page, &format!("evil.example:{port}"), ""),
        &[403, 421],
        "GET / with a rebound name in Host",
    );

    let errors = browser.errors();
    assert!(
        errors.is_empty(),
        "{}",
        fail(&format!("the page logged errors: {errors:#?}"))
    );
    drop(_shot);
    drop(browser);
    dev.stop();
    eprintln!("[{:?}] done", started.elapsed());
}

#[test]
fn listening_beyond_loopback_needs_the_printed_token() {
    let _turn = turn();
    let project = TestProject::init("robot");
    let (dev, served) = dev(
        &project,
        &[
            "--headless",
            "--web-listen",
            "0.0.0.0",
            "--web-port",
            "0",
            "--for",
            "120",
        ],
    );
    let fail = |what: &str| format!("{what}\n{}", dev.output());
    let token = served
        .token
        .clone()
        .unwrap_or_else(|| panic!("{}", fail("no ?token= in the URL of a 0.0.0.0 listener")));
    let port = served.port;
    let here = format!("127.0.0.1:{port}");
    let origin = format!("Origin: http://{here}\r\n");

    let answer = get(port, "/", &here, "");
    assert_eq!(
        answer.status,
        403,
        "{}",
        fail(&format!("GET / without the token:\n{}", answer.head))
    );
    let wrong: String = token
        .chars()
        .map(|c| if c == '0' { '1' } else { '0' })
        .collect();
    let answer = get(port, &format!("/?token={wrong}"), &here, "");
    assert_eq!(
        answer.status,
        403,
        "{}",
        fail(&format!("GET / with a wrong token:\n{}", answer.head))
    );
    let answer = get(port, &format!("/?token={token}"), &here, "");
    assert_eq!(
        answer.status,
        200,
        "{}",
        fail(&format!("GET / with the token:\n{}", answer.head))
    );
    let cookie = answer.header("set-cookie");
    assert!(
        cookie
            .iter()
            .any(|c| c.starts_with(&format!("m10_token={token}"))
                && c.contains("HttpOnly")
                && c.contains("SameSite=Strict")),
        "{}",
        fail(&format!("the token's cookie:\n{}", answer.head))
    );
    // The page's other files come with the cookie alone.
    let answer = get(
        port,
        "/app.js",
        &here,
        &format!("Cookie: m10_token={token}\r\n"),
    );
    assert_eq!(
        answer.status,
        200,
        "{}",
        fail(&format!("GET /app.js with the cookie:\n{}", answer.head))
    );

    let answer = upgrade(port, "/ws", &origin);
    assert_eq!(
        answer.status,
        403,
        "{}",
        fail(&format!(
            "a WebSocket upgrade without the token:\n{}",
            answer.head
        ))
    );
    assert_upgraded(
        &upgrade(port, &format!("/ws?token={token}"), &origin),
        "a WebSocket upgrade with the token",
    );
    assert_upgraded(
        &upgrade(
            port,
            "/ws",
            &format!("{origin}Cookie: m10_token={token}\r\n"),
        ),
        "a WebSocket upgrade with the token's cookie",
    );
    // SIGINT once the session is up (its nodes started), not while it is still starting.
    support::until(
        "the listener's first message",
        Duration::from_secs(60),
        || project.log("listener").contains("heard: "),
    );
    dev.stop();
}
