"""An independent YOLOv8 decode, in numpy, to check mecha10-vision's against.

Usage: yolo_reference.py MODEL IMAGE.rgb WIDTH HEIGHT INPUT CONF IOU OUT_DIR

Letterboxes the RGB8 image into an INPUT x INPUT square without resizing (the image must fit,
one side equal to INPUT), so preprocessing is exact: pad with 114, scale to 0..1. Runs the
model with onnxruntime, then: best class per anchor, keep score > CONF, class-wise greedy NMS
(suppress IoU > IOU, most confident first, stable), boxes back to frame pixels and clamped,
empty boxes dropped. Writes to OUT_DIR: input.f32 (the NCHW tensor), output.f32 and
output.json ({"shape": [...], "detections": [...]}).
"""
import json
import os
import sys

import numpy as np
import onnxruntime as ort


def main():
    model, image, width, height, size, conf_t, iou_t, out = sys.argv[1:9]
    width, height, size = int(width), int(height), int(size)
    conf_t, iou_t = np.float32(conf_t), np.float32(iou_t)
    rgb = np.fromfile(image, dtype=np.uint8).reshape(height, width, 3)
    assert max(width, height) == size and min(width, height) <= size
    top = int(round((size - height) / 2 - 0.1))
    left = int(round((size - width) / 2 - 0.1))
    canvas = np.full((size, size, 3), 114, dtype=np.uint8)
    canvas[top : top + height, left : left + width] = rgb
    tensor = (canvas.astype(np.float32) / np.float32(255.0)).transpose(2, 0, 1)[None]
    tensor = np.ascontiguousarray(tensor)

    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    session = ort.InferenceSession(model, options, providers=["CPUExecutionProvider"])
    output = session.run(None, {session.get_inputs()[0].name: tensor})[0]

    rows = output[0]  # [4 + C, N]
    scores = rows[4:].T  # [N, C]
    best = scores.argmax(axis=1)
    conf = scores.max(axis=1)
    keep = np.nonzero(conf > conf_t)[0]
    cx, cy, w, h = (rows[i, keep] for i in range(4))
    half = np.float32(2.0)
    corners = np.stack([cx - w / half, cy - h / half, cx + w / half, cy + h / half], axis=1)
    conf, best = conf[keep], best[keep]
    order = np.argsort(-conf, kind="stable")

    kept = []
    for i in order:
        suppressed = False
        for j in kept:
            if best[j] != best[i]:
                continue
            a, b = corners[i], corners[j]
            iw = max(min(a[2], b[2]) - max(a[0], b[0]), np.float32(0))
            ih = max(min(a[3], b[3]) - max(a[1], b[1]), np.float32(0))
            inter = iw * ih
            union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
            if union > 0 and inter / union > iou_t:
                suppressed = True
                break
        if not suppressed:
            kept.append(i)

    detections = []
    for i in kept:
        x1, y1, x2, y2 = corners[i]
        x1, x2 = np.clip([x1 - left, x2 - left], 0, width)
        y1, y2 = np.clip([y1 - top, y2 - top], 0, height)
        if x2 > x1 and y2 > y1:
            detections.append(
                {
                    "class_index": int(best[i]),
                    "confidence": float(conf[i]),
                    "bbox": [float(x1), float(y1), float(x2 - x1), float(y2 - y1)],
                }
            )

    os.makedirs(out, exist_ok=True)
    tensor.astype("<f4").tofile(os.path.join(out, "input.f32"))
    output.astype("<f4").tofile(os.path.join(out, "output.f32"))
    with open(os.path.join(out, "output.json"), "w") as f:
        json.dump({"shape": list(output.shape), "detections": detections}, f)


if __name__ == "__main__":
    main()
