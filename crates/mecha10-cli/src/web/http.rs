//! The web view's HTTP side: one request head read and judged, before anything is served.
//!
//! The page is three static files and one WebSocket, all `GET`, so this is not a web server
//! in general: it reads one request head (at most [`MAX_HEAD`] bytes, within
//! [`HEAD_TIMEOUT`]), decides, answers and closes, or hands the connection to the WebSocket.
//! What it decides, on every request and on the WebSocket's upgrade alike:
//!
//! - **`Host`** must name this server: an IP address, `localhost`, or this machine's host
//!   name (with or without `.local`), with the server's port. A DNS-rebinding page has its
//!   own domain name there, and is refused.
//! - **`Origin`**, when the browser sends one, must be this server's own origin
//!   (`http://` + the `Host`). A page of another site cannot read the topics or drive.
//! - **The token**, when the server has one (a listen address other than loopback), must be
//!   in the query (`?token=`) or in the `m10_token` cookie that the server sets on the first
//!   request that had it right. It is compared in constant time.

use std::collections::HashMap;
use std::time::Duration;

/// The longest request head read.
pub(crate) const MAX_HEAD: usize = 8 * 1024;

/// How long a client has to send its request head.
pub(crate) const HEAD_TIMEOUT: Duration = Duration::from_secs(5);

/// The cookie that carries the token after the first request.
pub(crate) const TOKEN_COOKIE: &str = "m10_token";

/// One request head, as far as the web view cares.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Request {
    pub(crate) method: String,
    /// The path without its query.
    pub(crate) path: String,
    /// The query's `key=value` pairs (not percent-decoded: tokens are hex).
    pub(crate) query: HashMap<String, String>,
    /// Header names lower-cased; a repeated header keeps its first value.
    pub(crate) headers: HashMap<String, String>,
}

impl Request {
    pub(crate) fn header(&self, name: &str) -> Option<&str> {
        self.headers.get(name).map(String::as_str)
    }

    /// Whether this asks for a WebSocket.
    pub(crate) fn is_upgrade(&self) -> bool {
        self.header("upgrade")
            .is_some_and(|u| u.eq_ignore_ascii_case("websocket"))
            && self.header("connection").is_some_and(|c| {
                c.split(',')
                    .any(|t| t.trim().eq_ignore_ascii_case("upgrade"))
            })
    }

    /// The value of cookie `name`.
    pub(crate) fn cookie(&self, name: &str) -> Option<&str> {
        self.header("cookie")?.split(';').find_map(|pair| {
            let (k, v) = pair.trim().split_once('=')?;
            (k == name).then_some(v)
        })
    }
}

/// What reading a head found.
#[derive(Debug, PartialEq, Eq)]
pub(crate) enum Parsed {
    /// A whole head, and its length in bytes.
    Complete(Request, usize),
    /// More bytes are needed.
    Partial,
    /// Not an HTTP/1.x request head.
    Invalid(String),
}

/// Parses the request head at the start of `bytes`.
pub(crate) fn parse(bytes: &[u8]) -> Parsed {
    let mut headers = [httparse::EMPTY_HEADER; 48];
    let mut request = httparse::Request::new(&mut headers);
    match request.parse(bytes) {
        Ok(httparse::Status::Complete(len)) => {
            let (Some(method), Some(target)) = (request.method, request.path) else {
                return Parsed::Invalid("no method or target".into());
            };
            let (path, query) = target.split_once('?').unwrap_or((target, ""));
            let query = query
                .split('&')
                .filter(|p| !p.is_empty())
                .map(|p| {
                    let (k, v) = p.split_once('=').unwrap_or((p, ""));
                    (k.to_owned(), v.to_owned())
                })
                .collect();
            let mut map = HashMap::new();
            for h in request.headers.iter() {
                let Ok(value) = std::str::from_utf8(h.value) else {
                    return Parsed::Invalid(format!("header {} is not UTF-8", h.name));
                };
                map.entry(h.name.to_ascii_lowercase())
                    .or_insert_with(|| value.trim().to_owned());
            }
            Parsed::Complete(
                Request {
                    method: method.to_owned(),
                    path: path.to_owned(),
                    query,
                    headers: map,
                },
                len,
            )
        }
        Ok(httparse::Status::Partial) => Parsed::Partial,
        Err(e) => Parsed::Invalid(e.to_string()),
    }
}

/// Who may be served: the server's port, its token, and the machine's names.
#[derive(Debug, Clone)]
pub(crate) struct Guard {
    pub(crate) port: u16,
    /// Required when the server listens beyond loopback.
    pub(crate) token: Option<String>,
    /// This machine's host names, lower-case (`robot`, also accepted as `robot.local`).
    pub(crate) hostnames: Vec<String>,
}

/// Why a request is refused: the status and a line for the body (and the log).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Refusal {
    pub(crate) status: u16,
    pub(crate) reason: String,
}

fn refuse(status: u16, reason: impl Into<String>) -> Refusal {
    Refusal {
        status,
        reason: reason.into(),
    }
}

/// What an accepted request brought: whether the token came in the query (the answer then
/// sets the cookie).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Admitted {
    pub(crate) set_cookie: bool,
}

impl Guard {
    /// Judges a request head: every request, the WebSocket's upgrade included.
    pub(crate) fn check(&self, request: &Request) -> Result<Admitted, Refusal> {
        let host = self.check_host(request)?;
        if let Some(origin) = request.header("origin") {
            let ours = format!("http://{host}");
            if !origin.eq_ignore_ascii_case(&ours) {
                return Err(refuse(
                    403,
                    format!("Origin `{origin}` is not this server's ({ours})"),
                ));
            }
        }
        let Some(token) = &self.token else {
            return Ok(Admitted { set_cookie: false });
        };
        if request
            .query
            .get("token")
            .is_some_and(|t| same(t.as_bytes(), token.as_bytes()))
        {
            return Ok(Admitted { set_cookie: true });
        }
        if request
            .cookie(TOKEN_COOKIE)
            .is_some_and(|t| same(t.as_bytes(), token.as_bytes()))
        {
            return Ok(Admitted { set_cookie: false });
        }
        Err(refuse(
            403,
            "this server listens beyond loopback and needs its token: open the URL `mecha10` printed (it ends in ?token=...)",
        ))
    }

    /// The request's `Host`, if it names this server: none, or another name (a DNS-rebinding
    /// page's), is refused. The web view's check, and the Foxglove server's.
    pub(crate) fn check_host<'r>(&self, request: &'r Request) -> Result<&'r str, Refusal> {
        let host = request
            .header("host")
            .ok_or_else(|| refuse(400, "no Host header"))?;
        if !self.host_is_ours(host) {
            return Err(refuse(
                403,
                format!("Host `{host}` is not this server (a DNS-rebinding page?)"),
            ));
        }
        Ok(host)
    }

    /// Whether `host` (a `Host` header: name or address, and port) names this server.
    fn host_is_ours(&self, host: &str) -> bool {
        let (name, port) = match host.rsplit_once(':') {
            // `[::1]:8710`, `127.0.0.1:8710`, `robot:8710`; a bare IPv6 address has no port.
            Some((name, port)) if !name.ends_with(':') && port.parse::<u16>().is_ok() => {
                (name, port.parse::<u16>().ok())
            }
            _ => (host, None),
        };
        // Browsers always send the port when it is not 80.
        if port.unwrap_or(80) != self.port {
            return false;
        }
        let name = name.trim_start_matches('[').trim_end_matches(']');
        let name = name.to_ascii_lowercase();
        if name.parse::<std::net::IpAddr>().is_ok() || name == "localhost" {
            return true;
        }
        let bare = name.strip_suffix(".local").unwrap_or(&name);
        self.hostnames.iter().any(|h| h == bare || *h == name)
    }
}

/// Constant-time equality of two byte strings of the same length.
fn same(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// The headers every answer carries: no caching, no framing by other sites (a framed page
/// could be clicked into driving), no referrer (the URL can hold the token), and a policy
/// that allows only the page's own script, style and connections.
pub(crate) const SECURITY_HEADERS: &str = "Cache-Control: no-store\r\n\
X-Content-Type-Options: nosniff\r\n\
X-Frame-Options: DENY\r\n\
Referrer-Policy: no-referrer\r\n\
Content-Security-Policy: default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data: blob:; connect-src 'self'; frame-ancestors 'none'; base-uri 'none'; form-action 'none'\r\n";

/// A whole answer with a body.
pub(crate) fn response(status: u16, content_type: &str, body: &[u8], extra: &str) -> Vec<u8> {
    let reason = match status {
        200 => "OK",
        204 => "No Content",
        400 => "Bad Request",
        403 => "Forbidden",
        404 => "Not Found",
        405 => "Method Not Allowed",
        431 => "Request Header Fields Too Large",
        503 => "Service Unavailable",
        _ => "Error",
    };
    let mut out = format!(
        "HTTP/1.1 {status} {reason}\r\nContent-Type: {content_type}\r\nContent-Length: {}\r\nConnection: close\r\n{SECURITY_HEADERS}{extra}\r\n",
        body.len()
    )
    .into_bytes();
    out.extend_from_slice(body);
    out
}

/// The `Set-Cookie` header that keeps the token for the page's other requests.
pub(crate) fn token_cookie(token: &str) -> String {
    format!("Set-Cookie: {TOKEN_COOKIE}={token}; HttpOnly; SameSite=Strict; Path=/\r\n")
}

/// The answer that accepts a WebSocket upgrade, or why it cannot be.
pub(crate) fn upgrade_response(request: &Request, extra: &str) -> Result<Vec<u8>, Refusal> {
    if request.header("sec-websocket-version") != Some("13") {
        return Err(refuse(400, "WebSocket version 13 only"));
    }
    let key = request
        .header("sec-websocket-key")
        .ok_or_else(|| refuse(400, "no Sec-WebSocket-Key"))?;
    let accept = tokio_tungstenite::tungstenite::handshake::derive_accept_key(key.as_bytes());
    Ok(format!(
        "HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Accept: {accept}\r\n{extra}\r\n"
    )
    .into_bytes())
}

/// This machine's host name, lower-case, if it has one.
pub(crate) fn hostname() -> Option<String> {
    let mut buf = [0u8; 256];
    // SAFETY: gethostname(2) writes at most `buf.len()` bytes into our buffer.
    let rc = unsafe { libc::gethostname(buf.as_mut_ptr().cast(), buf.len()) };
    if rc != 0 {
        return None;
    }
    let end = buf.iter().position(|b| *b == 0).unwrap_or(buf.len());
    let name = std::str::from_utf8(&buf[..end])
        .ok()?
        .trim()
        .to_ascii_lowercase();
    (!name.is_empty()).then_some(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn head(lines: &[&str]) -> Request {
        let text = format!("{}\r\n\r\n", lines.join("\r\n"));
        match parse(text.as_bytes()) {
            Parsed::Complete(r, len) => {
                assert_eq!(len, text.len());
                r
            }
            other => panic!("{other:?}"),
        }
    }

    fn guard(token: Option<&str>) -> Guard {
        Guard {
            port: 8710,
            token: token.map(str::to_owned),
            hostnames: vec!["rover".into()],
        }
    }

    #[test]
    fn loopback_requests_from_the_page_itself_pass() {
        let g = guard(None);
        for host in [
            "127.0.0.1:8710",
            "localhost:8710",
            "[::1]:8710",
            "ROVER:8710",
            "rover.local:8710",
        ] {
            let r = head(&["GET / HTTP/1.1", &format!("Host: {host}")]);
            assert_eq!(g.check(&r), Ok(Admitted { set_cookie: false }), "{host}");
            let r = head(&[
                "GET /ws HTTP/1.1",
                &format!("Host: {host}"),
                &format!("Origin: http://{host}"),
            ]);
            assert!(g.check(&r).is_ok(), "{host}");
        }
    }

    #[test]
    fn foreign_origins_rebinding_names_and_other_ports_are_refused() {
        let g = guard(None);
        let cases: &[&[&str]] = &[
            &[
                "GET / HTTP/1.1",
                "Host: 127.0.0.1:8710",
                "Origin: http://evil.example",
            ],
            &["GET /ws HTTP/1.1", "Host: 127.0.0.1:8710", "Origin: null"],
            &[
                "GET / HTTP/1.1",
                "Host: 127.0.0.1:8710",
                "Origin: http://127.0.0.1:9999",
            ],
            &[
                "GET / HTTP/1.1",
                "Host: 127.0.0.1:8710",
                "Origin: https://127.0.0.1:8710",
            ],
            &["GET / HTTP/1.1", "Host: evil.example:8710"],
            &["GET / HTTP/1.1", "Host: rover.evil.example:8710"],
            &["GET / HTTP/1.1", "Host: 127.0.0.1:9999"],
            &["GET / HTTP/1.1", "Host: 127.0.0.1"],
        ];
        for lines in cases {
            let r = head(lines);
            let refusal = g.check(&r).expect_err(&format!("{lines:?}"));
            assert_eq!(refusal.status, 403, "{lines:?}");
        }
        let r = head(&["GET / HTTP/1.1"]);
        assert_eq!(g.check(&r).unwrap_err().status, 400);
    }

    #[test]
    fn with_a_token_only_the_query_or_its_cookie_admits() {
        let g = guard(Some("0123abcd"));
        let bare = head(&["GET / HTTP/1.1", "Host: 10.0.0.5:8710"]);
        assert_eq!(g.check(&bare).unwrap_err().status, 403);
        let wrong = head(&["GET /?token=0123abce HTTP/1.1", "Host: 10.0.0.5:8710"]);
        assert_eq!(g.check(&wrong).unwrap_err().status, 403);
        let short = head(&["GET /?token=0123 HTTP/1.1", "Host: 10.0.0.5:8710"]);
        assert_eq!(g.check(&short).unwrap_err().status, 403);
        let query = head(&["GET /?token=0123abcd HTTP/1.1", "Host: 10.0.0.5:8710"]);
        assert_eq!(g.check(&query), Ok(Admitted { set_cookie: true }));
        let cookie = head(&[
            "GET /app.js HTTP/1.1",
            "Host: 10.0.0.5:8710",
            "Cookie: a=b; m10_token=0123abcd",
        ]);
        assert_eq!(g.check(&cookie), Ok(Admitted { set_cookie: false }));
        // The token never makes a foreign origin acceptable.
        let csrf = head(&[
            "GET /ws?token=0123abcd HTTP/1.1",
            "Host: 10.0.0.5:8710",
            "Origin: http://evil.example",
        ]);
        assert_eq!(g.check(&csrf).unwrap_err().status, 403);
    }

    #[test]
    fn upgrades_are_recognised_and_answered_per_rfc_6455() {
        let r = head(&[
            "GET /ws HTTP/1.1",
            "Host: 127.0.0.1:8710",
            "Upgrade: websocket",
            "Connection: keep-alive, Upgrade",
            "Sec-WebSocket-Version: 13",
            "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==",
        ]);
        assert!(r.is_upgrade());
        let answer = String::from_utf8(upgrade_response(&r, "").unwrap()).unwrap();
        // RFC 6455's own example key and accept value.
        assert!(answer.contains("Sec-WebSocket-Accept: s3pPLMBiTxaQ9kYGzzhZRbK+xOo=\r\n"));
        let plain = head(&["GET / HTTP/1.1", "Host: 127.0.0.1:8710"]);
        assert!(!plain.is_upgrade());
    }

    #[test]
    fn heads_that_are_partial_or_not_http_are_told_apart() {
        assert_eq!(parse(b"GET / HTTP/1.1\r\nHost: x"), Parsed::Partial);
        assert!(matches!(
            parse(b"\x16\x03\x01 tls hello"),
            Parsed::Invalid(_)
        ));
        let r = head(&[
            "GET /a?x=1&token=t&flag HTTP/1.1",
            "Host: h:1",
            "HOST: second",
        ]);
        assert_eq!(r.path, "/a");
        assert_eq!(r.query.get("token").map(String::as_str), Some("t"));
        assert_eq!(r.query.get("flag").map(String::as_str), Some(""));
        assert_eq!(r.header("host"), Some("h:1"));
    }

    proptest::proptest! {
        /// Whatever arrives, parsing and judging never panic, and nothing without our own
        /// Host is admitted.
        #[test]
        fn arbitrary_heads_never_panic(bytes in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..600)) {
            if let Parsed::Complete(r, _) = parse(&bytes) {
                let verdict = guard(Some("tok")).check(&r);
                if verdict.is_ok() {
                    proptest::prop_assert!(r.header("host").is_some());
                }
            }
        }
    }
}
