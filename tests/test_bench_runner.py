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


def test_a_table_goes_under_its_command_and_replaces_the_old_one(tmp_path):
    path = tmp_path / "RESULTS_x.md"
    path.write_text("intro\n\n<!-- t -->\nold table\n<!-- /t -->\n\nafter\n")
    bench.write_table(path, "t", "python bench/x.py --write", ["| a |", "|---|", "| 1 |"])
    text = path.read_text()
    assert "old table" not in text and text.startswith("intro") and text.rstrip().endswith("after")
    block = text.split("<!-- t -->\n")[1].split("<!-- /t -->")[0].splitlines()
    assert block[0] == "Command: `python bench/x.py --write`" and block[2:5] == ["| a |", "|---|", "| 1 |"]
    assert block[-1].startswith("Machine: ")
