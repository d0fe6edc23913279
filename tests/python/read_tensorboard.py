"""Prints, as JSON, every scalar TensorBoard's own reader finds in a directory of event
files: {tag: [[step, value], ...]}. Used by tests/tests/tensorboard.rs."""

import json
import sys

from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

accumulator = EventAccumulator(sys.argv[1], size_guidance={"scalars": 0})
accumulator.Reload()
print(json.dumps({
    tag: [[event.step, event.value] for event in accumulator.Scalars(tag)]
    for tag in accumulator.Tags()["scalars"]
}))
