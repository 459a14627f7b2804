"""End-to-end smoke run of the main job at a tiny scale."""

import json

from tbtl_learner.foundation_demo import main


def test_main_job_writes_a_picture_per_family(tmp_path, capsys):
    assert main(["--out", str(tmp_path), "--variants", "1"]) == 0
    for family in ("reach", "throw", "bic", "cast"):
        png = tmp_path / f"{family}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    report = json.loads((tmp_path / "imitation.json").read_text())
    assert set(report["families"]) == {"reach", "throw", "bic", "cast"}
    assert report["families"]["reach"]["imitation_success_rate"] == 1.0
    assert "episodes/s" in capsys.readouterr().out
