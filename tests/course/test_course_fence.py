"""A course where the daemon's fence keeps the vehicle from (flyer/course/fence.py): a
live session refuses it before anything starts; the pilot model is warned and flies."""

from pathlib import Path

import pytest
import yaml

from flyer.cli import main
from flyer.config import load_config
from flyer.course.course import generate_course, save_course
from flyer.course.fence import fence_fit

ROOT = Path(__file__).resolve().parents[2]
FIELD = {"safety": {"geofence_radius_m": 150, "geofence_ceiling_m": 60, "floor_m": 20}}


def _config(tmp_path: Path, **extra) -> Path:
    cfg = tmp_path / "field.yaml"
    cfg.write_text(yaml.safe_dump({
        **FIELD, "records": {"root": str(tmp_path / "flights")}, "logging": {"level": "error"},
        "inputs": {"paddles": {"source": "serial",
                               "serial": {"device": str(tmp_path / "no-paddles")}}}, **extra}))
    return cfg


def test_the_default_course_fits_the_default_fence_and_not_a_small_fields():
    course = generate_course(1)
    assert fence_fit(course, load_config(ROOT / "configs" / "sim.yaml").safety).fits
    small = fence_fit(course, load_config(ROOT / "configs" / "field.yaml").safety)
    assert not small.fits and (small.max_radius_m, small.min_alt_m, small.max_alt_m) == \
        (120, 20, 50)
    assert len(small.outside) == 75 and small.outside[0] == "#3 at 141 m from home"
    fitted = generate_course(1, radius_m=small.max_radius_m, min_alt_m=small.min_alt_m,
                             max_alt_m=small.max_alt_m)  # the line's own advice
    assert fence_fit(fitted, load_config(ROOT / "configs" / "field.yaml").safety).fits


@pytest.mark.parametrize("protocol", [False, True])
def test_a_live_session_on_a_course_past_the_fence_does_not_start(tmp_path, capsys, protocol):
    """With configs/field.yaml's fence (150 m, 60 m ceiling) the default course (out to
    220 m, up to 88 m) armed, took off and scored 75.9 % for the model: the real vehicle
    would have hovered at the fence. Refused now, before the device wait: one line, exit 2,
    nothing flown. With --protocol on a course that fits, its own training and passive
    courses (220 m) are refused the same way."""
    course = tmp_path / "c.yaml"
    fits = dict(radius_m=100, min_alt_m=25, max_alt_m=45) if protocol else {}
    save_course(generate_course(1, count=5, **fits), course)
    args = ["course", "--pilot", "live", "--config", str(_config(tmp_path)),
            "--course", str(course), "--input-wait", "1"]
    code = main(args + (["--protocol", "--passive-s", "6", "--training-s", "30"]
                        if protocol else []))
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1, err
    what = "the protocol's passive course" if protocol else "--course"
    assert err.startswith(f"flyer course --pilot live: {what}: ")
    assert "lie where the config's fence keeps the vehicle from" in err
    assert "not started" in err and "waiting for the person's input" not in err
    assert not (tmp_path / "flights").exists()


def test_the_pilot_model_is_warned_and_flies_the_course_anyway(tmp_path, capsys):
    course = tmp_path / "c.yaml"
    save_course(generate_course(1, count=5), course)
    out = tmp_path / "r.json"
    code = main(["course", "--config", str(_config(tmp_path)), "--course", str(course),
                 "--mode", "attitude", "--json", str(out)])
    err = capsys.readouterr().err
    assert code == 0, err
    warning = [line for line in err.splitlines() if "warning" in line]
    assert len(warning) == 1 and "a live session would refuse it" in warning[0]
    assert "--radius 110 --min-alt 20 --max-alt 50" in warning[0]  # 150 less the 40 m margin
    assert out.exists()
