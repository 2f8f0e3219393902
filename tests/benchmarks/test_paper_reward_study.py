"""benchmarks/paper_reward_study.py: the figure's data, as its JSON record stores it, and the figure drawn from it."""

from __future__ import annotations

import json


def _run(path, evaluations, monitor_rows):
    path.mkdir()
    (path / "evaluations.json").write_text(json.dumps(evaluations))
    (path / "monitor").mkdir()
    lines = ['#{"t_start": 0}', "r,l,t"] + [f"{r},{n},0.0" for r, n in monitor_rows]
    (path / "monitor" / "0.monitor.csv").write_text("\n".join(lines) + "\n")
    return path


def test_the_figure_s_data_is_read_from_each_run_and_redraws_from_json(load_benchmark, tmp_path):
    study = load_benchmark("paper_reward_study")
    runs = [("eq11", _run(tmp_path / "eq11", [{"step": 100, "success_rate": 0.25, "return_mean": 1.0}],
                          [(1.5, 50), (2.5, 50)])),
            ("eq11_seed1", _run(tmp_path / "eq11_seed1", [], []))]
    data = study.curves(runs)
    assert data["eq11"]["evaluations"] == [{"step": 100, "success_rate": 0.25}]
    assert data["eq11"]["monitor"]["returns"] == [1.5, 2.5] and len(data["eq11"]["monitor"]["steps"]) == 2
    assert data["eq11_seed1"] == {"evaluations": [], "monitor": {"steps": [], "returns": []}}
    again = json.loads(json.dumps(data))  # what paper_reward_study.json holds
    assert again == data
    study.plot(again, tmp_path / "out" / "study.png")
    assert (tmp_path / "out" / "study.png").stat().st_size > 0
