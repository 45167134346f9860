"""Kill a real collection process mid-run, restart it, and get exactly the dataset an
uninterrupted collection gives."""

import signal
import subprocess
import sys
import time

import numpy as np
import zarr

from pile_drake.data.collect import CollectConfig, sample_pile_seed
from pile_drake.data.dataset import PushDataset, collect

ARGS = [
    "--kind",
    "random",
    "--samples",
    "48",
    "--seed",
    "2",
    "--resolution",
    "8",
    "--chunk",
    "4",
    "--carrots",
    "20-40",
    "--no-progress",
]


def done_chunks(path):
    try:
        return int(zarr.open_group(str(path), mode="r")["chunk_done"][:].sum())
    except Exception:
        return 0


def test_killed_collection_resumes_to_exactly_the_requested_samples(tmp_path):
    out = tmp_path / "killed.zarr"
    cmd = [sys.executable, "-m", "pile_drake.cli", "collect", *ARGS, "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while done_chunks(out) < 3 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    written = done_chunks(out)
    assert 3 <= written < 12, "the collection must be killed part-way"
    assert not PushDataset(out).complete
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    resumed = PushDataset(out)
    assert resumed.complete and len(resumed) == 48
    config = CollectConfig(kind="random", samples=48, seed=2, resolution=8, chunk=4, carrots_min=20, carrots_max=40)
    reference = tmp_path / "reference.zarr"
    collect(config, reference, progress=False)
    assert resumed.digest() == PushDataset(reference).digest()
    seeds = resumed.arrays()["pile_seed"]
    assert len(np.unique(seeds)) == 48 and list(seeds) == [sample_pile_seed(2, i) for i in range(48)]
