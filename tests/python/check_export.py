"""Checks an exported network against the Q-values the launcher's own network gives.

Usage: check_export.py EXPECTED.json MODEL.safetensors MODEL.onnx
EXPECTED.json holds {"observations": [[...]], "q_values": [[...]], "greedy": [...]}.
The safetensors file is run forward in numpy, as its README snippet reads it; the ONNX
file by onnxruntime. Both must give the Q-values to 1e-5 and the same greedy actions
(where the best two Q-values are more than 1e-5 apart). Prints the largest errors as JSON.
Used by tests/tests/export.rs.
"""

import json
import sys

import numpy as np
import onnxruntime
from safetensors import safe_open

expected = json.load(open(sys.argv[1]))
observations = np.array(expected["observations"], dtype=np.float32)
q_expected = np.array(expected["q_values"], dtype=np.float32)
greedy_expected = np.array(expected["greedy"])

with safe_open(sys.argv[2], "np") as f:
    metadata = f.metadata()
    tensors = {name: f.get_tensor(name) for name in f.keys()}


def linear(x, name, relu):
    y = x @ tensors[f"{name}.weight"].T + tensors[f"{name}.bias"]
    return np.maximum(y, 0) if relu else y


def chain(x, names):
    for k, name in enumerate(names):
        x = linear(x, name, k + 1 < len(names))
    return x


offset = np.array(json.loads(metadata["input_offset"]), dtype=np.float32)
scale = np.array(json.loads(metadata["input_scale"]), dtype=np.float32)
hidden = json.loads(metadata["hidden"])
one_hot = json.loads(metadata.get("one_hot", "null"))
x = (observations - offset) * scale
if one_hot is not None:
    # Observation value K as N indicators of 1..=N, clamped, in its place (or after it).
    k, count = one_hot["input"], one_hot["count"]
    counted = np.clip(observations[:, k : k + 1], 1, count)
    indicators = np.maximum(0, 1 - np.abs(counted - np.arange(1, count + 1, dtype=np.float32)))
    kept = k + 1 if one_hot.get("keep_value", False) else k  # the scaled value stays before them
    x = np.concatenate([x[:, :kept], indicators, x[:, k + 1 :]], axis=1)
if metadata["dueling"] == "true":
    trunk = linear(x, "trunk.0", True)
    value = chain(trunk, [f"value.{2 * k}" for k in range(len(hidden))])
    advantage = chain(trunk, [f"advantage.{2 * k}" for k in range(len(hidden))])
    q_numpy = value + advantage - advantage.mean(axis=1, keepdims=True)
else:
    q_numpy = chain(x, [str(2 * k) for k in range(len(hidden) + 1)])

session = onnxruntime.InferenceSession(sys.argv[3], providers=["CPUExecutionProvider"])
q_onnx = session.run(["q_values"], {"observation": observations})[0]

top_two = np.sort(q_expected, axis=1)[:, -2:]
clear = top_two[:, 1] - top_two[:, 0] > 1e-5
errors = {}
for name, q in [("numpy over safetensors", q_numpy), ("onnxruntime", q_onnx)]:
    assert q.shape == q_expected.shape, (name, q.shape, q_expected.shape)
    error = float(np.abs(q - q_expected).max())
    assert error <= 1e-5, f"{name}: Q-values differ by up to {error}"
    greedy = q.argmax(axis=1)
    assert (greedy[clear] == greedy_expected[clear]).all(), f"{name}: greedy actions differ"
    errors[name] = error
print(json.dumps({"max_abs_error": errors, "clear_rows": int(clear.sum())}))
