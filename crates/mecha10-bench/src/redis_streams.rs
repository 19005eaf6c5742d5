//! Redis Streams, the transport upstream Mecha10 uses, measured the way its nodes use it: one
//! connection `XADD`s, another waits in `XREADGROUP ... BLOCK`. A minimal RESP client keeps the
//! benchmark free of a Redis crate.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use anyhow::{bail, Context as _, Result};
use mecha10_messaging::wall_clock_ns;
use serde_json::{json, Value};

/// The `redis-server` on `PATH`, if any.
pub(crate) fn find_server() -> Option<std::path::PathBuf> {
    std::env::var_os("PATH")?
        .to_str()?
        .split(':')
        .map(|d| std::path::Path::new(d).join("redis-server"))
        .find(|p| p.is_file())
}

struct Server(Child);

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// One-way latency of 8-byte messages through a Redis stream.
pub(crate) async fn latency(server: &std::path::Path) -> Result<Value> {
    let server = server.to_path_buf();
    tokio::task::spawn_blocking(move || measure(&server)).await?
}

fn measure(server: &std::path::Path) -> Result<Value> {
    let port = std::net::TcpListener::bind("127.0.0.1:0")?
        .local_addr()?
        .port();
    let _server = Server(
        Command::new(server)
            .args([
                "--port",
                &port.to_string(),
                "--bind",
                "127.0.0.1",
                "--save",
                "",
                "--appendonly",
                "no",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .context("starting redis-server")?,
    );
    let connect = || -> Result<Resp> {
        for _ in 0..100 {
            if let Ok(s) = TcpStream::connect(("127.0.0.1", port)) {
                s.set_nodelay(true)?;
                return Resp::new(s);
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        bail!("redis-server did not accept connections on port {port}")
    };
    let mut producer = connect()?;
    let mut consumer = connect()?;
    producer.call(&["XGROUP", "CREATE", "bench", "g", "$", "MKSTREAM"])?;
    const COUNT: usize = 2000;
    let reader = std::thread::spawn(move || -> Result<Vec<u64>> {
        let mut samples = Vec::with_capacity(COUNT);
        while samples.len() < COUNT {
            let reply = consumer.call(&[
                "XREADGROUP",
                "GROUP",
                "g",
                "c",
                "COUNT",
                "1",
                "BLOCK",
                "0",
                "NOACK",
                "STREAMS",
                "bench",
                ">",
            ])?;
            let now = wall_clock_ns();
            let t0 = first_field_value(&reply)
                .and_then(|v| v.parse::<u64>().ok())
                .unwrap_or(0);
            if t0 != 0 {
                samples.push(now.saturating_sub(t0));
            }
        }
        Ok(samples)
    });
    for i in 0..COUNT + 50 {
        let t0 = if i < 50 { 1 } else { wall_clock_ns() };
        producer.call(&[
            "XADD",
            "bench",
            "MAXLEN",
            "~",
            "10000",
            "*",
            "t",
            &t0.to_string(),
        ])?;
        std::thread::sleep(Duration::from_micros(500));
    }
    let samples: Vec<u64> = reader
        .join()
        .map_err(|_| anyhow::anyhow!("reader panicked"))??;
    // The first 50 carried t0 = 1 (warm-up): drop those, whose "latency" is the clock itself.
    let samples = samples
        .into_iter()
        .filter(|ns| *ns < 1_000_000_000_000)
        .collect();
    Ok(json!({"xadd_to_xreadgroup_8B": crate::pubsub::summarize(samples)}))
}

#[derive(Debug)]
enum Reply {
    Simple(String),
    Bulk(Option<String>),
    Array(Option<Vec<Reply>>),
}

fn first_field_value(reply: &Reply) -> Option<String> {
    // [[stream, [[id, [field, value]]]]]
    let Reply::Array(Some(streams)) = reply else {
        return None;
    };
    let Reply::Array(Some(stream)) = streams.first()? else {
        return None;
    };
    let Reply::Array(Some(entries)) = stream.get(1)? else {
        return None;
    };
    let Reply::Array(Some(entry)) = entries.first()? else {
        return None;
    };
    let Reply::Array(Some(fields)) = entry.get(1)? else {
        return None;
    };
    match fields.get(1)? {
        Reply::Bulk(Some(v)) => Some(v.clone()),
        _ => None,
    }
}

struct Resp {
    reader: BufReader<TcpStream>,
    writer: TcpStream,
}

impl Resp {
    fn new(stream: TcpStream) -> Result<Self> {
        Ok(Self {
            writer: stream.try_clone()?,
            reader: BufReader::new(stream),
        })
    }

    fn call(&mut self, args: &[&str]) -> Result<Reply> {
        let mut out = format!("*{}\r\n", args.len());
        for a in args {
            out.push_str(&format!("${}\r\n{a}\r\n", a.len()));
        }
        self.writer.write_all(out.as_bytes())?;
        let reply = self.read()?;
        if let Reply::Simple(s) = &reply {
            if let Some(err) = s.strip_prefix('-') {
                bail!("redis: {err}");
            }
        }
        Ok(reply)
    }

    fn read(&mut self) -> Result<Reply> {
        let mut line = String::new();
        self.reader.read_line(&mut line)?;
        let line = line.trim_end_matches("\r\n");
        let (kind, rest) = line.split_at(1.min(line.len()));
        Ok(match kind {
            "+" => Reply::Simple(rest.to_string()),
            "-" => Reply::Simple(format!("-{rest}")),
            ":" => Reply::Simple(rest.to_string()),
            "$" => {
                let len: i64 = rest.parse()?;
                if len < 0 {
                    Reply::Bulk(None)
                } else {
                    let mut buf = vec![0u8; len as usize + 2];
                    self.reader.read_exact(&mut buf)?;
                    buf.truncate(len as usize);
                    Reply::Bulk(Some(String::from_utf8_lossy(&buf).into_owned()))
                }
            }
            "*" => {
                let len: i64 = rest.parse()?;
                if len < 0 {
                    Reply::Array(None)
                } else {
                    Reply::Array(Some((0..len).map(|_| self.read()).collect::<Result<_>>()?))
                }
            }
            other => bail!("unexpected RESP reply kind {other:?}"),
        })
    }
}
