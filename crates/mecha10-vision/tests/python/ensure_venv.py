"""Create (once) the Python venv the mecha10-vision tests use, and print its interpreter's path.

Several test binaries run at once, so creation happens under an exclusive lock; a venv that
finished installing is marked with a file naming its requirements and is reused as is.
"""
import fcntl
import os
import subprocess
import sys
import venv

REQUIREMENTS = [
    "onnx",
    "onnxruntime",
    "numpy",
    "rapidocr-onnxruntime",
    "nudenet",
    # The official zenoh client, for mecha10-cli's interop test; the version of the zenoh crate.
    "eclipse-zenoh==1.10.2",
    # The reference MCAP reader, for mecha10-cli's recording tests.
    "mcap",
    # The reference JSON Schema validator, for the same: every message fits its channel's schema.
    "jsonschema",
]


def main() -> int:
    root = os.path.abspath(sys.argv[1])
    python = os.path.join(root, "bin", "python")
    marker = os.path.join(root, ".mecha10-ready")
    wanted = "\n".join(REQUIREMENTS) + "\n"
    os.makedirs(os.path.dirname(root), exist_ok=True)
    with open(root + ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if os.path.exists(marker) and open(marker).read() == wanted:
            print(python)
            return 0
        if not os.path.exists(python):
            venv.EnvBuilder(with_pip=True, clear=True).create(root)
        pip = subprocess.run(
            [python, "-m", "pip", "install", "--quiet", *REQUIREMENTS],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        if pip.returncode != 0:
            sys.stderr.write(
                "pip could not install the test requirements "
                f"({' '.join(REQUIREMENTS)}) into {root}; is PyPI reachable?\n"
                + pip.stdout
            )
            return 1
        with open(marker, "w") as out:
            out.write(wanted)
    print(python)
    return 0


if __name__ == "__main__":
    sys.exit(main())
