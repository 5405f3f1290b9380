"""``knowno sim`` writes a self-contained recording and reports the speed; bad input exits 2."""
from knowno_drake.cli import main


def test_sim_writes_html_and_prints_realtime_factor(tmp_path, capsys):
    out = tmp_path / "rec.html"
    assert main(["sim", "--station", "tabletop", "--duration", "0.2", "--html", str(out),
                 "--no-cameras"]) == 0
    text = out.read_text()
    assert text.lstrip().lower().startswith("<!doctype html") or "<html" in text[:500].lower()
    assert "realtime_factor=" in capsys.readouterr().out


def test_sim_rejects_a_scenario_for_another_station(tmp_path, capsys):
    f = tmp_path / "k.yaml"
    f.write_text("station: kitchen\n")
    code = main(["sim", "--station", "tabletop", "--scenario", str(f), "--duration", "0.1",
                 "--html", str(tmp_path / "x.html")])
    assert code == 2 and "station" in capsys.readouterr().err
    assert not (tmp_path / "x.html").exists()
