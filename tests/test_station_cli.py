"""``knowno sim`` writes a self-contained recording and reports the speed; bad input exits 2."""
import pytest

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
    code = main(["sim", "--station", "tabletop", "--station-config", str(f), "--duration", "0.1",
                 "--html", str(tmp_path / "x.html")])
    assert code == 2 and "station" in capsys.readouterr().err
    assert not (tmp_path / "x.html").exists()


@pytest.mark.parametrize("text, expected", [
    ("station: tabletop\nobjects: [{name: unicorn}]\n", "field 'objects.0.name': unknown object"),
    ("station: tabletop\ndrake: {directives: [{add_model: {name: x, file: "
     "package://knowno_drake/objects/unicorn.sdf}}]}\n",
     "field 'drake.directives.0.add_model.file': model file"),
    ("station: tabletop\ndrake: {model_drivers: {ur5: !PidDriver {}}}\n",
     "field 'drake.model_drivers.ur5': unknown type !PidDriver"),
    ("station: tabletop\ndrake: {model_drivers: {ur6: !InverseDynamicsDriver {}}}\n",
     "field 'drake.model_drivers.ur6': driver for unknown model"),
    ("station: tabletop\ndrake: {plant_config: {time_stepp: 0.01}}\n",
     "field 'drake.plant_config.time_stepp': unknown field"),
    ("station: tabletop\ndrake: {directives: [{add_weld: {parent: world, child: ur6::base}}]}\n",
     "field 'drake.directives': cannot build the station"),
], ids=["object", "model-file", "driver-type", "driver-model", "typo", "weld-model"])
def test_sim_rejects_a_bad_scenario_in_one_line(tmp_path, capsys, text, expected):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    code = main(["sim", "--station", "tabletop", "--station-config", str(f), "--duration", "0.1",
                 "--html", str(tmp_path / "x.html")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and f"{f}:2, {expected}" in err, err  # its line
    assert f.read_text() == text and not (tmp_path / "x.html").exists()
