//! Redis Streams, the transport upstream Mecha10 uses, measured the way its nodes use it: one
//! connection `XADD`s, another waits in `XREADGROUP ... BLOCK`. The consumer is measured twice:
//! as a plain thread blocked in `read`, and as a task on a 2-worker tokio runtime awaiting a
//! tokio `TcpStream`, as an upstream (async) node does. A minimal RESP client, with one reply
//! parser for its blocking and its async form, keeps the benchmark free of a Redis crate.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use anyhow::{bail, Context as _, Result};
use mecha10_messaging::wall_clock_ns;
use serde_json::{json, Value};

/// Messages measured per consumer, after [`WARMUP`] not counted.
const COUNT: usize = 2000;
const WARMUP: usize = 50;

/// The `XREADGROUP` every consumer repeats: one entry at a time, waiting for as long as it takes.
const READ_ONE: [&str; 12] = [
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
    "",
    ">",
];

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

/// One-way latency of 8-byte messages through a Redis stream, for both consumers. Call it
/// outside any tokio runtime: it builds the consumer task's own.
pub(crate) fn latency(server: &std::path::Path) -> Result<Value> {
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
    let connect = || -> Result<TcpStream> {
        for _ in 0..100 {
            if let Ok(s) = TcpStream::connect(("127.0.0.1", port)) {
                s.set_nodelay(true)?;
                return Ok(s);
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        bail!("redis-server did not accept connections on port {port}")
    };
    let mut producer = Resp::new(connect()?);
    let blocking_thread = {
        let mut consumer = Resp::new(connect()?);
        producer.call(&["XGROUP", "CREATE", "thread", "g", "$", "MKSTREAM"])?;
        let reader = std::thread::spawn(move || -> Result<Vec<(u64, u64)>> {
            let mut read = READ_ONE;
            read[10] = "thread";
            let mut samples = Vec::with_capacity(COUNT + WARMUP);
            while samples.len() < COUNT + WARMUP {
                let reply = consumer.call(&read)?;
                samples.push(arrival(&reply, wall_clock_ns()));
            }
            Ok(samples)
        });
        produce(&mut producer, "thread")?;
        reader
            .join()
            .map_err(|_| anyhow::anyhow!("reader panicked"))??
    };
    let tokio_task = {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()?;
        let stream = connect()?;
        stream.set_nonblocking(true)?;
        producer.call(&["XGROUP", "CREATE", "task", "g", "$", "MKSTREAM"])?;
        let reader = rt.spawn(async move {
            let mut consumer = AsyncResp::new(tokio::net::TcpStream::from_std(stream)?);
            let mut read = READ_ONE;
            read[10] = "task";
            let mut samples = Vec::with_capacity(COUNT + WARMUP);
            while samples.len() < COUNT + WARMUP {
                let reply = consumer.call(&read).await?;
                samples.push(arrival(&reply, wall_clock_ns()));
            }
            Ok::<_, anyhow::Error>(samples)
        });
        produce(&mut producer, "task")?;
        rt.block_on(reader)??
    };
    Ok(json!({
        "consumer_blocking_thread_8B": crate::pubsub::summarize(measured(blocking_thread)),
        "consumer_tokio_task_8B": crate::pubsub::summarize(measured(tokio_task)),
        "method": "XADD from a thread, paced at 2 kHz, to XREADGROUP ... COUNT 1 BLOCK 0 NOACK on a second connection: a thread blocked in read, or a task on a 2-worker tokio runtime awaiting a tokio TcpStream; the time travels as the entry's one field",
    }))
}

/// `XADD`s [`WARMUP`] entries carrying 0 and then [`COUNT`] carrying their wall-clock time.
fn produce(producer: &mut Resp, stream: &str) -> Result<()> {
    let mut pacer = crate::pubsub::Pacer::new(Duration::from_micros(500));
    for i in 0..COUNT + WARMUP {
        let t0 = if i < WARMUP { 0 } else { wall_clock_ns() };
        producer.call(&[
            "XADD",
            stream,
            "MAXLEN",
            "~",
            "10000",
            "*",
            "t",
            &t0.to_string(),
        ])?;
        pacer.wait();
    }
    Ok(())
}

/// The sent time of an `XREADGROUP` reply's entry (0 for a warm-up entry), and `now`.
fn arrival(reply: &Reply, now: u64) -> (u64, u64) {
    let t0 = first_field_value(reply)
        .and_then(|v| v.parse::<u64>().ok())
        .unwrap_or(0);
    (t0, now)
}

fn measured(arrivals: Vec<(u64, u64)>) -> Vec<u64> {
    arrivals
        .into_iter()
        .filter(|&(t0, _)| t0 != 0)
        .map(|(t0, now)| now.saturating_sub(t0))
        .collect()
}

#[derive(Debug, PartialEq)]
enum Reply {
    Simple(String),
    Error(String),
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

/// A command as RESP: an array of bulk strings.
fn encode(args: &[&str]) -> Vec<u8> {
    let mut out = format!("*{}\r\n", args.len());
    for a in args {
        out.push_str(&format!("${}\r\n{a}\r\n", a.len()));
    }
    out.into_bytes()
}

/// Parses one reply from the front of `buf`: the reply and the bytes it took, or `None` while
/// the reply is still incomplete.
fn parse(buf: &[u8]) -> Result<Option<(Reply, usize)>> {
    let Some(end) = buf.windows(2).position(|w| w == b"\r\n") else {
        return Ok(None);
    };
    let line = std::str::from_utf8(&buf[..end]).context("RESP line is not UTF-8")?;
    let after_line = end + 2;
    let (kind, rest) = line.split_at(1.min(line.len()));
    let reply = match kind {
        "+" | ":" => (Reply::Simple(rest.to_string()), after_line),
        "-" => (Reply::Error(rest.to_string()), after_line),
        "$" => {
            let len: i64 = rest.parse()?;
            if len < 0 {
                (Reply::Bulk(None), after_line)
            } else {
                let end = after_line + len as usize;
                if buf.len() < end + 2 {
                    return Ok(None);
                }
                let text = String::from_utf8_lossy(&buf[after_line..end]).into_owned();
                (Reply::Bulk(Some(text)), end + 2)
            }
        }
        "*" => {
            let len: i64 = rest.parse()?;
            if len < 0 {
                (Reply::Array(None), after_line)
            } else {
                let mut items = Vec::with_capacity(len as usize);
                let mut at = after_line;
                for _ in 0..len {
                    let Some((item, used)) = parse(&buf[at..])? else {
                        return Ok(None);
                    };
                    items.push(item);
                    at += used;
                }
                (Reply::Array(Some(items)), at)
            }
        }
        other => bail!("unexpected RESP reply kind {other:?}"),
    };
    Ok(Some(reply))
}

/// Bytes read from a connection, from which whole replies are taken.
#[derive(Default)]
struct ReplyBuffer(Vec<u8>);

impl ReplyBuffer {
    fn take(&mut self) -> Result<Option<Reply>> {
        let Some((reply, used)) = parse(&self.0)? else {
            return Ok(None);
        };
        self.0.drain(..used);
        match reply {
            Reply::Error(e) => bail!("redis: {e}"),
            reply => Ok(Some(reply)),
        }
    }
}

/// The blocking client.
struct Resp {
    stream: TcpStream,
    replies: ReplyBuffer,
}

impl Resp {
    fn new(stream: TcpStream) -> Self {
        Self {
            stream,
            replies: ReplyBuffer::default(),
        }
    }

    fn call(&mut self, args: &[&str]) -> Result<Reply> {
        self.stream.write_all(&encode(args))?;
        let mut chunk = [0u8; 4096];
        loop {
            if let Some(reply) = self.replies.take()? {
                return Ok(reply);
            }
            let n = self.stream.read(&mut chunk)?;
            if n == 0 {
                bail!("redis closed the connection");
            }
            self.replies.0.extend_from_slice(&chunk[..n]);
        }
    }
}

/// The async client, as an upstream node holds it.
struct AsyncResp {
    stream: tokio::net::TcpStream,
    replies: ReplyBuffer,
}

impl AsyncResp {
    fn new(stream: tokio::net::TcpStream) -> Self {
        Self {
            stream,
            replies: ReplyBuffer::default(),
        }
    }

    async fn call(&mut self, args: &[&str]) -> Result<Reply> {
        use tokio::io::{AsyncReadExt, AsyncWriteExt};
        self.stream.write_all(&encode(args)).await?;
        let mut chunk = [0u8; 4096];
        loop {
            if let Some(reply) = self.replies.take()? {
                return Ok(reply);
            }
            let n = self.stream.read(&mut chunk).await?;
            if n == 0 {
                bail!("redis closed the connection");
            }
            self.replies.0.extend_from_slice(&chunk[..n]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const XREADGROUP_REPLY: &[u8] =
        b"*1\r\n*2\r\n$5\r\nbench\r\n*1\r\n*2\r\n$3\r\n1-0\r\n*2\r\n$1\r\nt\r\n$4\r\n1234\r\n";

    #[test]
    fn a_command_is_an_array_of_bulk_strings() {
        assert_eq!(
            encode(&["XADD", "s", "*"]),
            b"*3\r\n$4\r\nXADD\r\n$1\r\ns\r\n$1\r\n*\r\n"
        );
    }

    #[test]
    fn an_xreadgroup_reply_gives_its_entry_field() {
        let (reply, used) = parse(XREADGROUP_REPLY).unwrap().unwrap();
        assert_eq!(used, XREADGROUP_REPLY.len());
        assert_eq!(first_field_value(&reply).as_deref(), Some("1234"));
    }

    #[test]
    fn a_reply_split_across_reads_waits_for_its_last_byte() {
        for cut in 0..XREADGROUP_REPLY.len() {
            assert!(parse(&XREADGROUP_REPLY[..cut]).unwrap().is_none(), "{cut}");
        }
    }

    #[test]
    fn an_error_reply_is_an_error() {
        let mut replies = ReplyBuffer(b"-ERR no such key\r\n+OK\r\n".to_vec());
        assert!(replies.take().is_err());
        assert_eq!(replies.take().unwrap(), Some(Reply::Simple("OK".into())));
    }
}
