//! The one HTTP client setup of the framework: `llm-command`'s chat-completions calls and
//! `mecha10 models pull`'s downloads use it, so both trust the same roots and say the same
//! things when a request fails.

use std::sync::Arc;
use std::time::Duration;

/// How long a request may take.
#[derive(Debug, Clone, Copy)]
pub struct Timeouts {
    /// Connecting, TLS included.
    pub connect: Duration,
    /// Until the response's head arrives.
    pub response: Duration,
    /// The whole exchange, body included; `None` for a download that may take long while it
    /// moves.
    pub total: Option<Duration>,
}

/// An agent with TLS on ring and the machine's roots (see [`root_certs`]), the given
/// timeouts and a `mecha10/<version>` user agent. HTTP errors (4xx, 5xx) come back as
/// [`ureq::Error::StatusCode`] unless `statuses_as_errors` is false, when the caller reads the
/// error's body itself.
pub fn agent(timeouts: Timeouts, statuses_as_errors: bool) -> ureq::Agent {
    // ring rather than aws-lc-rs, whose C build costs minutes; ring lacks only the
    // post-quantum key exchange.
    #[allow(deprecated)]
    let provider = Arc::new(rustls::crypto::ring::default_provider());
    let tls = ureq::tls::TlsConfig::builder()
        .unversioned_rustls_crypto_provider(provider)
        .root_certs(root_certs())
        .build();
    ureq::Agent::config_builder()
        .tls_config(tls)
        .timeout_connect(Some(timeouts.connect))
        .timeout_recv_response(Some(timeouts.response))
        .timeout_recv_body(None)
        .timeout_global(timeouts.total)
        .http_status_as_error(statuses_as_errors)
        .user_agent(concat!("mecha10/", env!("CARGO_PKG_VERSION")))
        .build()
        .into()
}

/// Where TLS roots come from, as OpenSSL-based tools (curl, pip) take them: the file in
/// `SSL_CERT_FILE`, else the system bundle, else the Mozilla roots built in. A company proxy's
/// own CA, added to the system bundle, is then trusted here as it is by the rest of the machine.
fn root_certs() -> ureq::tls::RootCerts {
    let candidates = std::env::var_os("SSL_CERT_FILE")
        .map(std::path::PathBuf::from)
        .into_iter()
        .chain(SYSTEM_BUNDLES.iter().map(std::path::PathBuf::from));
    for path in candidates {
        let Ok(pem) = std::fs::read(&path) else {
            continue;
        };
        let certs: Vec<ureq::tls::Certificate<'static>> = ureq::tls::parse_pem(&pem)
            .filter_map(|item| match item {
                Ok(ureq::tls::PemItem::Certificate(c)) => Some(c),
                _ => None,
            })
            .collect();
        if !certs.is_empty() {
            return ureq::tls::RootCerts::from(certs);
        }
    }
    ureq::tls::RootCerts::WebPki
}

const SYSTEM_BUNDLES: &[&str] = &[
    "/etc/ssl/certs/ca-certificates.crt",
    "/etc/pki/tls/certs/ca-bundle.crt",
    "/etc/ssl/cert.pem",
];

/// One line saying why a request failed. It names no header, so no credential.
pub fn describe(e: &ureq::Error) -> String {
    match e {
        ureq::Error::StatusCode(code) => {
            format!("the server answered HTTP {code}{}", status_text(*code))
        }
        ureq::Error::HostNotFound => {
            "the host name could not be resolved (no network, or no DNS?)".into()
        }
        ureq::Error::Io(io) => io_reason(io),
        ureq::Error::Timeout(t) => format!("timed out ({t})"),
        ureq::Error::ConnectionFailed => "the connection failed".into(),
        ureq::Error::BadUri(uri) => format!("`{uri}` is not a URL that can be fetched"),
        other => other.to_string(),
    }
}

/// What an HTTP status usually means, as a parenthesised suffix (or nothing).
pub fn status_text(code: u16) -> &'static str {
    match code {
        401 | 403 => " (access denied)",
        404 => " (not found)",
        429 => " (too many requests; try again later)",
        500..=599 => " (a server error)",
        _ => "",
    }
}

/// Why an I/O error of a connection happened, in words.
pub fn io_reason(e: &std::io::Error) -> String {
    use std::io::ErrorKind;
    match e.kind() {
        ErrorKind::ConnectionRefused => "the connection was refused".into(),
        ErrorKind::ConnectionReset => "the connection was reset".into(),
        ErrorKind::UnexpectedEof => "the connection closed before the answer was complete".into(),
        ErrorKind::TimedOut => "timed out".into(),
        _ if e.to_string().contains("lookup address") => {
            format!("the host name could not be resolved ({e})")
        }
        _ => e.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refused_connection_is_said_in_words() {
        // Port 9 (discard) on localhost is closed on any sane test machine; bind-and-drop
        // makes sure of it.
        let port = {
            let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
            listener.local_addr().unwrap().port()
        };
        let agent = agent(
            Timeouts {
                connect: Duration::from_secs(5),
                response: Duration::from_secs(5),
                total: Some(Duration::from_secs(5)),
            },
            true,
        );
        let e = agent
            .get(&format!("http://127.0.0.1:{port}/"))
            .call()
            .unwrap_err();
        let said = describe(&e);
        assert!(
            said.contains("refused") || said.contains("connection failed"),
            "{said}"
        );
    }

    #[test]
    fn statuses_have_their_usual_meaning() {
        assert_eq!(status_text(401), " (access denied)");
        assert_eq!(status_text(503), " (a server error)");
        assert_eq!(status_text(418), "");
    }
}
