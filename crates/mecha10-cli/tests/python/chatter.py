"""Listen and talk on a Mecha10 session's /chatter with the official zenoh client.

    python3 chatter.py tcp/127.0.0.1:PORT listen [COUNT]   # print messages as JSON lines
    python3 chatter.py tcp/127.0.0.1:PORT talk             # say hello every 0.1 s

PORT is the one `mecha10 dev` prints ("bus router on ...").
"""
import json
import struct
import sys
import time

import zenoh

KEY = "mecha10/chatter"  # the topic /chatter


def envelope(attachment):
    """The Mecha10 header a message carries as its attachment, or None."""
    if attachment is None or len(attachment) < 27 or attachment[0] != 2:
        return None
    _, encoding, _, seq, timestamp_ns, _ = struct.unpack_from("<BBBQQQ", attachment)
    return {
        "publisher": attachment[27:].decode(),
        "seq": seq,
        "timestamp_ns": timestamp_ns,
        "encoding": {1: "json", 2: "raw"}.get(encoding),
    }


def listen(session, count):
    with session.declare_subscriber(KEY) as subscriber:
        for n, sample in enumerate(subscriber, start=1):
            attachment = sample.attachment
            header = envelope(attachment.to_bytes() if attachment else None)
            line = dict(header or {"publisher": None})
            if line.get("encoding", "json") == "json":
                line["data"] = json.loads(sample.payload.to_bytes())
            print(json.dumps(line), flush=True)
            if n == count:
                return


def talk(session):
    count = 0
    while True:
        count += 1
        message = {"message": f"Hello from Python #{count}", "count": count}
        session.put(KEY, json.dumps(message), encoding=zenoh.Encoding.APPLICATION_JSON)
        time.sleep(0.1)


def main():
    router, command = sys.argv[1], sys.argv[2]
    config = zenoh.Config()
    config.insert_json5("mode", json.dumps("client"))
    config.insert_json5("connect/endpoints", json.dumps([router]))
    with zenoh.open(config) as session:
        if command == "listen":
            listen(session, int(sys.argv[3]) if len(sys.argv) > 3 else 0)
        else:
            talk(session)


if __name__ == "__main__":
    main()
