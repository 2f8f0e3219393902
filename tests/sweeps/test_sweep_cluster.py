"""``at-suite sweep --address``: a real head node on loopback (``ray start --head``), the sweep run against
it from another process, the node stopped at the end."""

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

pytest.importorskip("ray")

from at_suite.cli import main  # noqa: E402

pytestmark = pytest.mark.slow


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def head_node(tmp_path):
    ray_cli = shutil.which("ray") or pytest.skip("no ray command")
    port = _free_port()
    # its own process group, so that every process of this node (and nothing else) is stopped at the end
    proc = subprocess.Popen([ray_cli, "start", "--head", "--block", "--node-ip-address", "127.0.0.1",
                             "--port", str(port), "--num-cpus", "2", "--include-dashboard", "false",
                             "--disable-usage-stats"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True, env={**os.environ, "RAY_USAGE_STATS_ENABLED": "0"})
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            if proc.poll() is not None:
                pytest.fail(f"ray start exited with {proc.returncode}")
            time.sleep(0.5)
        else:
            pytest.fail("the head node did not open its port")
        yield f"127.0.0.1:{port}"
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        # the address `ray start` left for a later ray.init() on this machine: the node is gone
        current = Path(tempfile.gettempdir(), "ray", "ray_current_cluster")
        if current.is_file() and current.read_text().strip().endswith(f":{port}"):
            current.unlink()


def test_a_sweep_runs_on_a_cluster_given_by_address(head_node, tmp_path):
    spec = tmp_path / "nav.yaml"
    spec.write_text("evaluate:\n  seeds: {start: 7, episodes: 2}\n  cells:\n"
                    "    - {env: Navigation, horizon: 10, policy: random}\n")
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "at_suite", "sweep", str(spec), "--out", str(out), "--address",
                           head_node, "--quiet"], capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    cell = json.loads((out / "sweep.json").read_text())["cells"][0]
    assert cell["status"] == "ok"
    single = tmp_path / "evaluate.json"
    assert main(["evaluate", "--env", "Navigation", "--horizon", "10", "--model", "random", "--seed", "7",
                 "--episodes", "2", "--workers", "1", "--quiet", "--json", str(single)]) == 0
    expected = json.loads(single.read_text())["per_episode"]
    assert [e["return"] for e in cell["record"]["per_episode"]] == [e["return"] for e in expected]
