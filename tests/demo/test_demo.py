"""The demo end to end at the tiny budget: it finishes, reports, reruns and recovers."""

import json

from paintnet.demo.pipeline import DemoConfig, run_demo


def test_demo_tiny_end_to_end_and_rerun(tmp_path):
    out = tmp_path / "demo"
    msgs: list[str] = []
    res = run_demo(DemoConfig(out=str(out), budget="tiny"), say=msgs.append)
    html = (out / "report.html").read_text()
    md = (out / "report.md").read_text()
    assert (
        "<table>" in html
        and "data:image/png;base64," in html
        and "http" not in html.split("<pre>")[0]
    )
    assert "| part |" in md and "**mean**" in md
    part = res["parts"][0]
    assert 0.0 <= part["pc_joined"] <= 100.0 and part["pcd"] > 0
    # The last stage plans the held-out part with paintnet plan.
    plan = json.loads((out / "plan" / part["name"] / "plan.json").read_text())
    assert plan["final"]["paintable_above_target_percent"] > 90 and "timing" in plan
    assert "paintnet plan on" in md
    # Every export format was written for the first held-out part.
    files = json.loads((out / "export" / ".done").read_text())["files"]
    for suffix in (".txt", ".csv", ".json", ".mod", ".src", ".dat"):
        assert any(f.endswith(suffix) for f in files), suffix
    # PC under both timing rules, each labelled; the programs and exports carry the run's timing
    assert "PC joined % per-pose" in md and "PC joined % const." in md and "L = " in md
    assert 0.0 <= part["pc_joined_constant_speed"] <= 100.0
    side = json.loads((out / "parts" / part["name"] / "predicted" / "prediction.json").read_text())
    assert side["timing"]["rule"] == "per-pose" and side["cycle_time_s"] > 0
    table = next(f for f in files if f.endswith("program.csv"))
    assert (out / "export" / table).read_text().splitlines()[0].endswith(",t_s")
    # A second run skips every finished stage.
    again: list[str] = []
    run_demo(DemoConfig(out=str(out), budget="tiny"), say=again.append)
    assert sum("already" in m for m in again) == 6
    # An interruption after training (parts stage not finished) is picked up where it stopped.
    (out / "parts" / ".done").unlink()
    (out / "export" / ".done").unlink()
    third: list[str] = []
    res3 = run_demo(DemoConfig(out=str(out), budget="tiny"), say=third.append)
    assert any("train: already trained" in m for m in third)
    assert res3["parts"][0]["name"] == part["name"]
