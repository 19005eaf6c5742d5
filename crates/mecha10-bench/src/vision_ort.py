"""onnxruntime from Python, the peer of the `vision` suite's ort backend.

Usage: python vision_ort.py MODEL INPUT.f32 HEIGHT WIDTH THREADS WARMUP ITERATIONS

Loads MODEL with `intra_op_num_threads` THREADS (0: onnxruntime's default), feeds it the
NCHW float32 tensor in INPUT.f32 (little-endian, [1, 3, HEIGHT, WIDTH], the very tensor the
Rust side runs), and times `session.run` alone, WARMUP runs first. Prints one JSON line: every
run's milliseconds and the onnxruntime version.
"""

import json
import sys
import time

import numpy as np
import onnxruntime as ort


def main():
    model, tensor, height, width, threads, warmup, iterations = sys.argv[1:8]
    options = ort.SessionOptions()
    options.intra_op_num_threads = int(threads)
    session = ort.InferenceSession(model, options, providers=["CPUExecutionProvider"])
    data = np.fromfile(tensor, dtype="<f4").reshape(1, 3, int(height), int(width))
    feed = {session.get_inputs()[0].name: data}
    for _ in range(int(warmup)):
        session.run(None, feed)
    times = []
    for _ in range(int(iterations)):
        start = time.perf_counter_ns()
        session.run(None, feed)
        times.append((time.perf_counter_ns() - start) / 1e6)
    print(json.dumps({"onnxruntime": ort.__version__, "ms": times}))


if __name__ == "__main__":
    main()
