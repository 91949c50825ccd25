"""``wavecouple bench``: the speed campaign runs end to end (quick sizes) and merges the results files."""
from wavecouple.services import bench


def test_quick_speed_campaign_runs_and_merges(tmp_path, capsys):
    out = tmp_path / "BENCHMARKS.md"
    assert bench.run_benchmarks(quick=True, out=out) == 0
    log = capsys.readouterr().out
    for name in bench.SPEED:
        assert f"== {name}: exit 0" in log
    text = out.read_text()
    assert text.startswith("# Benchmarks")
    for f in bench.results_files():  # every part, in the fixed order
        assert f.read_text().strip().splitlines()[0] in text


def test_a_failing_script_fails_the_campaign(tmp_path, monkeypatch, capsys):
    bad = tmp_path / "fails.py"
    bad.write_text("import sys; sys.exit(3)\n")
    monkeypatch.setattr(bench, "BENCH", tmp_path)
    monkeypatch.setattr(bench, "SPEED", {"fails.py": []})
    assert bench.run_benchmarks(out=tmp_path / "B.md") == 1
    assert "fails.py: exit 3" in capsys.readouterr().out
