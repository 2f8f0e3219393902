"""A training trial imports the sweep's ``--import`` code before its config is read: a trial of a user's
env (examples/drawer's SlideDrawer) trains in a process that had never seen it. No Ray: the trial runs
in this test's subprocess as a Tune worker would run it."""

import json
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DRAWER = ROOT / "examples" / "drawer" / "drawer_task.py"


def test_a_trial_of_a_users_env_trains_after_its_imports(tmp_path):
    script = textwrap.dedent(f"""
        import json, sys
        from at_suite.sweeps.spec import Trial
        from at_suite.sweeps.trials import train_trial
        config = {{"env": "SlideDrawer", "env_kwargs": {{"horizon": 20}}, "n_envs": 1, "total_steps": 30,
                  "hyperparameters": {{"learning_starts": 100, "batch_size": 16, "buffer_size": 1000,
                                      "policy_kwargs": {{"net_arch": [16]}}}},
                  "eval": {{"every_steps": 0, "episodes": 1}}, "checkpoint_every_steps": 0}}
        trial = Trial(name="drawer_seed0", config=config, seed=0)
        imports = sys.argv[1:]
        try:
            final = train_trial(trial, {str(tmp_path / 'out')!r}, imports=imports)
        except Exception as e:
            print(json.dumps({{"error": f"{{type(e).__name__}}: {{e}}"}}))
        else:
            print(json.dumps({{"episodes": final["episodes"]}}))
    """)
    run = lambda *imports: subprocess.run([sys.executable, "-c", script, *imports], cwd=ROOT, capture_output=True,
                                          text=True, timeout=600)
    without = run()
    assert without.returncode == 0, without.stderr
    assert "SlideDrawer" in json.loads(without.stdout.strip().splitlines()[-1])["error"]  # unknown without it
    proc = run(str(DRAWER))
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.strip().splitlines()[-1]) == {"episodes": 1}
    record = json.loads((tmp_path / "out" / "trials" / "drawer_seed0" / "run.json").read_text())
    assert record["finished"] and record["steps_done"] == 30
