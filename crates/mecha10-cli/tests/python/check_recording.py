"""Read a `mecha10 record` file as a tool from outside would, and say what it holds.

Usage: check_recording.py FILE.mcap

With Python's `mcap` package it reads every message; with `jsonschema` it checks each
channel's schema (draft 2020-12) and each message against its channel's schema; it decodes
the camera channels' images. It prints one JSON document:

    {"profile": ..., "messages": N, "summary_messages": N,
     "topics": {topic: {"schemas": [...], "message_encodings": [...], "messages": N}},
     "invalid": N, "errors": [the first few, as text],
     "images": {"WIDTHxHEIGHT encoding": N}}

and leaves the judging to the test that runs it, except that an unreadable file fails.
"""
import base64
import json
import sys

import jsonschema
from mcap.reader import make_reader

MAX_ERRORS = 10


def check_image(schema_name, message, problems):
    """The image `message` holds as "WIDTHxHEIGHT encoding", or None (and a problem)."""
    data = base64.b64decode(message["data"], validate=True)
    if schema_name == "foxglove.RawImage":
        width, height, step = message["width"], message["height"], message["step"]
        if message["encoding"] != "rgb8":
            problems.append(f"RawImage encoding {message['encoding']!r}, expected rgb8")
            return None
        if step != width * 3 or len(data) != height * step:
            problems.append(
                f"RawImage {width}x{height} step {step} holds {len(data)} bytes, "
                f"expected {height * width * 3}"
            )
            return None
        # A picture of something: not one colour throughout.
        if data == data[:3] * (width * height):
            problems.append(f"RawImage {width}x{height} is a single colour")
        return f"{width}x{height} rgb8"
    magic = {"jpeg": b"\xff\xd8\xff", "png": b"\x89PNG\r\n\x1a\n"}.get(message["format"])
    if magic is None or not data.startswith(magic):
        problems.append(f"CompressedImage of format {message['format']!r} is not one")
        return None
    extra = message.get("mecha10", {})
    return f"{extra.get('width')}x{extra.get('height')} {message['format']}"


def main():
    validators = {}
    topics = {}
    images = {}
    errors = []
    invalid = 0
    count = 0
    with open(sys.argv[1], "rb") as f:
        reader = make_reader(f)
        profile = reader.get_header().profile
        summary = reader.get_summary()
        for schema, channel, message in reader.iter_messages():
            count += 1
            entry = topics.setdefault(
                channel.topic, {"schemas": set(), "message_encodings": set(), "messages": 0}
            )
            entry["messages"] += 1
            entry["message_encodings"].add(channel.message_encoding)
            problems = []
            if schema is None or schema.encoding != "jsonschema":
                problems.append(f"channel has no JSON Schema ({schema and schema.encoding})")
            elif channel.message_encoding != "json":
                problems.append(f"message encoding {channel.message_encoding!r}")
            else:
                entry["schemas"].add(schema.name)
                if schema.id not in validators:
                    document = json.loads(schema.data)
                    cls = jsonschema.validators.validator_for(document)
                    cls.check_schema(document)
                    validators[schema.id] = cls(document)
                value = json.loads(message.data)
                for error in validators[schema.id].iter_errors(value):
                    path = "".join(f"[{p!r}]" for p in error.absolute_path)
                    problems.append(f"{schema.name}{path}: {error.message[:200]}")
                if not problems and schema.name in (
                    "foxglove.RawImage",
                    "foxglove.CompressedImage",
                ):
                    seen = check_image(schema.name, value, problems)
                    if seen:
                        images[seen] = images.get(seen, 0) + 1
            if problems:
                invalid += 1
                if len(errors) < MAX_ERRORS:
                    errors.append(f"{channel.topic} message {message.sequence}: {problems[0]}")
    print(
        json.dumps(
            {
                "profile": profile,
                "messages": count,
                "summary_messages": summary.statistics.message_count if summary else None,
                "topics": {
                    t: {k: sorted(v) if isinstance(v, set) else v for k, v in e.items()}
                    for t, e in sorted(topics.items())
                },
                "invalid": invalid,
                "errors": errors,
                "images": images,
            }
        )
    )


if __name__ == "__main__":
    main()
