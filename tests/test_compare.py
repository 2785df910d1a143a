"""fluidsim compare: two results folders, point by point, with bootstrap intervals."""

from .helpers import runner, timed_set


def test_compare_finds_a_slowdown_and_nothing_where_nothing_changed(tmp_path):
    """B is 1.5x slower at one point, the same at another; one point in each set alone. The
    slowdown's interval excludes 1, the unchanged one's holds it; --fail-above 10 exits 1 and
    --fail-above 80 exits 0; the points in one set are listed."""
    from typer.testing import CliRunner

    from fluidsim.cli import app

    a = timed_set(tmp_path / "a", {("x-n16", 16): 1.0, ("x-n64", 64): 4.0, ("x-n256", 256): 9.0}, seed=1)
    b = timed_set(tmp_path / "b", {("x-n16", 16): 1.5, ("x-n64", 64): 4.0, ("x-n1024", 1024): 20.0}, seed=2)
    from fluidsim.report.compare import compare

    table, only, problems = compare(a, b)
    by_n = table.set_index("n")
    assert by_n.loc[16, "change"] == "slower" and by_n.loc[16, "ci_low"] > 1.4 and abs(by_n.loc[16, "ratio"] - 1.5) < 0.05
    assert by_n.loc[64, "change"] == "no significant change" and by_n.loc[64, "ci_low"] < 1 < by_n.loc[64, "ci_high"]
    assert set(zip(only["n"], only["only_in"])) == {(256, "A"), (1024, "B")} and not problems
    runner = CliRunner()
    failed = runner.invoke(app, ["compare", str(a), str(b), "--out", str(tmp_path / "c1"), "--fail-above", "10"])
    assert failed.exit_code == 1, failed.output
    assert {"compare.md", "compare.csv", "compare.png", "compare.svg"} <= {p.name for p in (tmp_path / "c1").iterdir()}
    passed = runner.invoke(app, ["compare", str(a), str(b), "--out", str(tmp_path / "c2"), "--fail-above", "80"])
    assert passed.exit_code == 0, passed.output
    assert "Points in one set only" in passed.output
    missing = runner.invoke(app, ["compare", str(a), str(tmp_path / "nope")])
    assert missing.exit_code == 2 and "not a folder" in missing.stderr
