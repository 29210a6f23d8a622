"""Beam files: both forms, the shipped example, and errors that name the file and the key."""

from __future__ import annotations

import pytest

from hubbeam.beam import Beam, lab_arm
from hubbeam.beamfile import (
    BeamFileError,
    beam_from_mapping,
    beam_to_toml,
    example_path,
    load_beam,
)

DIRECT = """\
name = "test-arm"
length = 0.8
EI = 12.5
rho = 0.3
offset = 0.05
hub_inertia = 0.02
"""


def write(tmp_path, text, name="arm.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_shipped_example_is_lab_arm():
    beam = load_beam(example_path())
    assert beam == lab_arm()
    assert beam.name == lab_arm().name


def test_direct_form(tmp_path):
    beam = load_beam(write(tmp_path, DIRECT))
    assert beam == Beam(length=0.8, EI=12.5, rho=0.3, offset=0.05, hub_inertia=0.02)
    assert beam.name == "test-arm"


def test_material_form_matches_from_material():
    data = dict(length=1.2, E=2e11, density=7800, width=0.03, thickness=0.002, hub_inertia=0.5)
    beam = beam_from_mapping(data)
    assert beam == Beam.from_material(**data)


def test_defaults_offset_zero_and_name_from_file(tmp_path):
    text = "length = 1\nEI = 2\nrho = 3\nhub_inertia = 4\n"
    beam = load_beam(write(tmp_path, text, "my_arm.toml"))
    assert beam.offset == 0.0
    assert beam.name == "my_arm"


def test_round_trip_through_toml(tmp_path):
    beam = lab_arm()
    again = load_beam(write(tmp_path, beam_to_toml(beam)))
    assert again == beam
    assert again.EI == beam.EI  # exact, floats are written by repr
    assert again.name == beam.name


@pytest.mark.parametrize(
    ("text", "words"),
    [
        (DIRECT.replace("EI = 12.5\n", ""), ["'EI'", "missing"]),
        (DIRECT.replace("hub_inertia = 0.02\n", ""), ["'hub_inertia'", "missing"]),
        (DIRECT.replace("rho = 0.3", "rho = -0.3"), ["'rho'", "positive"]),
        (DIRECT.replace("length = 0.8", "length = 0"), ["'length'", "positive"]),
        (DIRECT.replace("offset = 0.05", "offset = -1.0"), ["'offset'", "non-negative"]),
        (DIRECT.replace("EI = 12.5", 'EI = "12.5"'), ["'EI'", "number"]),
        (DIRECT.replace("EI = 12.5", "EI = true"), ["'EI'", "number"]),
        (DIRECT.replace("EI = 12.5", "EI = nan"), ["'EI'", "finite"]),
        (DIRECT + "legnth = 1.0\n", ["unknown key 'legnth'", "did you mean 'length'"]),
        (DIRECT + "E = 1e9\n", ["cannot be mixed", "EI", "E"]),
        (DIRECT.replace('"test-arm"', '"a/b"'), ["'name'"]),
        (DIRECT.replace('"test-arm"', '""'), ["'name'"]),
        (DIRECT.replace('"test-arm"', '".."'), ["'name'", "nor be '.' or '..'"]),
        ("length = = 1\n", ["invalid TOML"]),
        (
            "length = 1\nE = 1e9\ndensity = 1000\nwidth = 0.01\nhub_inertia = 1\n",
            ["'thickness'", "material form"],
        ),
    ],
)
def test_errors_name_the_file_and_the_key(tmp_path, text, words):
    p = write(tmp_path, text)
    with pytest.raises(BeamFileError) as info:
        load_beam(p)
    msg = str(info.value)
    assert msg.startswith(str(p))
    for w in words:
        assert w in msg


def test_missing_file(tmp_path):
    with pytest.raises(BeamFileError, match="not found"):
        load_beam(tmp_path / "nope.toml")


def test_binary_file(tmp_path):
    p = tmp_path / "bin.toml"
    p.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(BeamFileError, match="not a text file"):
        load_beam(p)


def test_beam_to_toml_needs_hub_inertia():
    with pytest.raises(ValueError, match="hub_inertia"):
        beam_to_toml(Beam(length=1, EI=1, rho=1))


def test_tip_body_damping_and_friction_keys(tmp_path):
    from hubbeam.beam import rotary_flexible_link
    from hubbeam.beamfile import BeamFileError, beam_to_toml, load_beam

    p = tmp_path / "arm.toml"
    p.write_text(
        "length = 1.0\nEI = 2.0\nrho = 0.5\nhub_inertia = 0.1\ntip_mass = 0.1\n"
        "tip_inertia = 0.002\ndamping = [0.01, 0.02, 0.03]\nhub_friction = [0.015, 0.001]\n"
    )
    b = load_beam(p)
    assert (b.tip_mass, b.tip_inertia) == (0.1, 0.002)
    assert b.damping == (0.01, 0.02, 0.03) and b.hub_friction == (0.015, 0.001)
    q = tmp_path / "again.toml"
    q.write_text(beam_to_toml(b))
    assert load_beam(q) == b
    from hubbeam.beamfile import example_path

    shipped = example_path("rotary_flexible_link")
    assert load_beam(shipped) == rotary_flexible_link()
    for bad, key in (
        ("tip_mass = -0.1", "tip_mass"),
        ("tip_inertia = -1.0", "tip_inertia"),
        ("damping = 1.0", "damping"),
        ("damping = [0.1, 1.5]", "damping"),
        ('damping = "0.1"', "damping"),
        ("hub_friction = [0.1]", "hub_friction"),
        ("hub_friction = 0.1", "hub_friction"),
        ("hub_friction = [-0.1, 0.0]", "hub_friction"),
        ("hub_friction = [nan, 0.0]", "hub_friction"),
    ):
        p.write_text(f"length = 1.0\nEI = 2.0\nrho = 0.5\nhub_inertia = 0.1\n{bad}\n")
        with pytest.raises(BeamFileError, match=key):
            load_beam(p)


@pytest.mark.parametrize(
    "name",
    [
        "two\nlines",
        "nul\x00 bell\x07 esc\x1b del\x7f cr\r",
        'all at once: tab \t quote " backslash \\ newline \n unicode é ✓',
    ],
)
def test_beam_to_toml_escapes_every_character_toml_requires(tmp_path, name):
    import tomllib

    beam = Beam(length=1.0, EI=2.0, rho=0.5, hub_inertia=0.1, name=name)
    text = beam_to_toml(beam)
    assert "\n" not in text.splitlines()[0]
    assert tomllib.loads(text)["name"] == name  # was invalid TOML for a newline
    if not any(c in name for c in "/\\\0"):  # names load_beam accepts (directory names)
        assert load_beam(write(tmp_path, text)).name == name


def test_beam_to_toml_and_load_beam_refuse_arguments_of_the_wrong_type():
    with pytest.raises(TypeError, match=r"^beam must be a hubbeam\.Beam, got NoneType"):
        beam_to_toml(None)
    for bad in (None, 5):
        with pytest.raises(TypeError, match=f"^path must be .*got {type(bad).__name__}"):
            load_beam(bad)
