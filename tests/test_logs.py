"""The training log: metrics.csv rows and TensorBoard scalars, written without importing torch."""

from __future__ import annotations

import struct
import subprocess
import sys
from pathlib import Path

from jaxphase.logs import read_metrics

WRITE = """
import sys
from pathlib import Path
import numpy as np
from jaxphase.logs import RunLog
log = RunLog(Path(sys.argv[1]), resume=False)
metrics = {"loss": np.array([[0.5, 0.25], [1.5, 0.75]]), "beta": np.array([[0.0, 0.5], [0.0, 0.5]])}
log.write(0, 64, metrics, wall_s=1.0)
log.close()
print("torch imported:", "torch" in sys.modules)
"""


def _events(path: Path) -> list:
    """The Event records of a TensorBoard event file (TFRecord framing: length, its CRC, data, its CRC)."""
    from tensorboardX.proto import event_pb2

    data, events, at = path.read_bytes(), [], 0
    while at < len(data):
        (n,) = struct.unpack("<Q", data[at:at + 8])
        events.append(event_pb2.Event.FromString(data[at + 12:at + 12 + n]))
        at += 12 + n + 4
    return events


def test_run_log_writes_csv_rows_and_tensorboard_means_without_torch(tmp_path):
    done = subprocess.run([sys.executable, "-c", WRITE, str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "torch imported: False" in done.stdout  # tensorboardX imports torch when installed: 2 s a process
    rows = read_metrics(tmp_path / "metrics.csv")
    assert rows["iteration"].tolist() == [1, 1, 2, 2] and rows["env_steps"].tolist() == [64, 64, 128, 128]
    assert rows["loss"].tolist() == [0.5, 1.5, 0.25, 0.75]
    (events_file,) = (tmp_path / "tb").iterdir()
    scalars = {(v.tag, e.step): v.simple_value for e in _events(events_file) for v in e.summary.value}
    assert scalars == {("loss", 64): 1.0, ("loss", 128): 0.5, ("beta", 64): 0.0, ("beta", 128): 0.5}  # seed means
