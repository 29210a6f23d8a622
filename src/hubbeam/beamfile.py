"""Beam files: a :class:`~hubbeam.Beam` described in TOML.

A beam file is a flat TOML table in one of two forms (SI units throughout).

Direct form, the bending stiffness and the mass per unit length::

    name = "my-arm"        # optional, default: the file name without .toml
    length = 1.0           # [m], > 0
    EI = 18.4              # bending stiffness [N m^2], > 0
    rho = 0.54             # mass per unit length [kg/m], > 0
    offset = 0.04          # clamp distance from the axis [m], >= 0, optional (default 0)
    hub_inertia = 0.1      # hub inertia J0 [kg m^2], > 0

Material form, a rectangular strip bending across its thickness
(``EI = E width thickness^3 / 12``, ``rho = density width thickness``)::

    name = "lab-arm"
    length = 1.0           # [m]
    E = 69e9               # Young's modulus [Pa]
    density = 2700.0       # [kg/m^3]
    width = 0.05           # [m]
    thickness = 0.004      # [m]
    offset = 0.04          # [m], optional
    hub_inertia = 0.1      # [kg m^2]

Both forms take these optional keys (docs/theory.md section 12)::

    tip_mass = 0.1           # payload mass at the free end [kg], >= 0 (default 0)
    tip_inertia = 0.0        # payload rotary inertia [kg m^2], >= 0 (default 0)
    damping = 0.02           # modal damping ratio, 0 <= zeta < 1: one number, or one per
                             # mode as an array [0.02, 0.03, ...] (default 0)
    hub_friction = [0.015, 0.0]  # [viscous N m s/rad, coulomb N m], >= 0 (default none)

The two forms cannot be mixed. Unknown keys, missing keys, values of the wrong type and
values out of range are errors (:class:`BeamFileError`) whose message names the file and
the key. The shipped example is ``hubbeam/data/lab_arm.toml`` (:func:`example_path`).
"""

from __future__ import annotations

import difflib
import math
import tomllib
from collections.abc import Mapping
from importlib import resources
from pathlib import Path

from . import _validate as v
from .beam import Beam

__all__ = [
    "DIRECT_KEYS",
    "MATERIAL_KEYS",
    "BeamFileError",
    "beam_from_mapping",
    "beam_to_toml",
    "example_path",
    "load_beam",
]

#: Required keys of the direct form (``offset`` and ``name`` are optional in both forms).
DIRECT_KEYS = ("length", "EI", "rho", "hub_inertia")
#: Required keys of the material form.
MATERIAL_KEYS = ("length", "E", "density", "width", "thickness", "hub_inertia")
_OPTIONAL = ("name", "offset", "tip_mass", "tip_inertia", "damping", "hub_friction")
_KNOWN = tuple(dict.fromkeys(DIRECT_KEYS + MATERIAL_KEYS + _OPTIONAL))
_POSITIVE = ("length", "EI", "rho", "hub_inertia", "E", "density", "width", "thickness")
_UNITS = {
    "length": "m",
    "EI": "N m^2",
    "rho": "kg/m",
    "hub_inertia": "kg m^2",
    "E": "Pa",
    "density": "kg/m^3",
    "width": "m",
    "thickness": "m",
    "offset": "m",
    "tip_mass": "kg",
    "tip_inertia": "kg m^2",
    "damping": "ratio",
    "hub_friction": "N m s/rad, N m",
}


class BeamFileError(ValueError):
    """A beam file that cannot be read or does not describe a valid beam.

    The message starts with the file name and names the offending key.
    """


def example_path(name: str = "lab_arm") -> Path:
    """Path of a beam file shipped with hubbeam (``hubbeam/data/<name>.toml``)."""
    return Path(str(resources.files("hubbeam") / "data" / f"{name}.toml"))


def load_beam(path: str | Path) -> Beam:
    """Read a beam file.

    Parameters
    ----------
    path : str or Path
        A TOML file in the direct or the material form (see the module docstring).

    Returns
    -------
    Beam

    Raises
    ------
    BeamFileError
        If the file is missing, is not valid TOML, or does not describe a valid beam; the
        message names the file and the key.
    TypeError
        If ``path`` is not a path.
    """
    p = v.path_argument("path", path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise BeamFileError(f"{p}: beam file not found") from None
    except OSError as exc:
        raise BeamFileError(f"{p}: cannot read beam file: {exc.strerror or exc}") from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise BeamFileError(f"{p}: not a text file (expected TOML in UTF-8)") from None
    except tomllib.TOMLDecodeError as exc:
        raise BeamFileError(f"{p}: invalid TOML: {exc}") from None
    return beam_from_mapping(data, source=str(p), default_name=p.stem)


def beam_from_mapping(
    data: Mapping[str, object], *, source: str = "<beam>", default_name: str = "beam"
) -> Beam:
    """Build a :class:`Beam` from the parsed table of a beam file.

    Parameters
    ----------
    data : mapping
        Keys and values as in the module docstring.
    source : str
        Where the data came from, used in error messages.
    default_name : str
        The beam's name when ``data`` has no ``name``.

    Raises
    ------
    BeamFileError
        Naming ``source`` and the offending key.
    """
    _check_keys(data, source)
    form = _form(data, source)
    required = DIRECT_KEYS if form == "direct" else MATERIAL_KEYS
    missing = [k for k in required if k not in data]
    if missing:
        what = ", ".join(f"'{k}' [{_UNITS[k]}]" for k in missing)
        raise BeamFileError(
            f"{source}: missing key{'s' if len(missing) > 1 else ''} {what} "
            f"({form} form needs {', '.join(required)})"
        )
    values = {k: _number(data, k, source) for k in required}
    values["offset"] = _number(data, "offset", source) if "offset" in data else 0.0
    for key in ("tip_mass", "tip_inertia"):
        if key in data:
            values[key] = _number(data, key, source)
    for key in ("damping", "hub_friction"):
        if key in data:
            raw = data[key]
            if key == "damping" and not isinstance(raw, list):
                values[key] = _number(data, key, source)
            elif isinstance(raw, list) and all(
                isinstance(x, int | float) and not isinstance(x, bool) for x in raw
            ):
                values[key] = tuple(float(x) for x in raw)
            else:
                raise BeamFileError(
                    f"{source}: '{key}' must be "
                    + (
                        "a number or an array of numbers"
                        if key == "damping"
                        else "an array [viscous, coulomb]"
                    )
                    + f" [{_UNITS[key]}], got {raw!r}"
                )
    from .beam import damping_ratios, hub_friction

    try:
        if "damping" in values:
            damping_ratios("damping", values["damping"])
        if "hub_friction" in values:
            hub_friction("hub_friction", values["hub_friction"])
    except ValueError as exc:
        raise BeamFileError(f"{source}: {exc}") from None
    name = _name(data, source, default_name)
    from .plausibility import PlausibilityError, check_beam, check_material

    try:
        if form == "material":
            check_material(
                **{k: values[k] for k in ("length", "E", "density", "width", "thickness")}
            )
        beam = (
            Beam(name=name, **values)
            if form == "direct"
            else Beam.from_material(name=name, **values)
        )
        check_beam(beam)
        return beam
    except PlausibilityError as exc:
        raise BeamFileError(f"{source}: {exc}") from None
    except ValueError as exc:  # pragma: no cover - the checks above cover Beam's own
        raise BeamFileError(f"{source}: {exc}") from None


def _check_keys(data: Mapping[str, object], source: str) -> None:
    for key in data:
        if key not in _KNOWN:
            close = difflib.get_close_matches(str(key), _KNOWN, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise BeamFileError(
                f"{source}: unknown key '{key}'{hint}; known keys: {', '.join(_KNOWN)}"
            )


def _form(data: Mapping[str, object], source: str) -> str:
    direct = [k for k in ("EI", "rho") if k in data]
    material = [k for k in ("E", "density", "width", "thickness") if k in data]
    if direct and material:
        raise BeamFileError(
            f"{source}: keys {', '.join(direct)} (direct form) and {', '.join(material)} "
            "(material form) cannot be mixed; give EI and rho, or E, density, width and "
            "thickness"
        )
    return "material" if material else "direct"


def _number(data: Mapping[str, object], key: str, source: str) -> float:
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise BeamFileError(f"{source}: '{key}' must be a number [{_UNITS[key]}], got {value!r}")
    try:
        x = float(value)
    except OverflowError:
        raise BeamFileError(
            f"{source}: '{key}' = {str(value)[:20]}... is beyond float64's range [{_UNITS[key]}]"
        ) from None
    if not math.isfinite(x):
        raise BeamFileError(f"{source}: '{key}' must be finite, got {value!r}")
    if key in _POSITIVE and x <= 0.0:
        raise BeamFileError(f"{source}: '{key}' must be positive [{_UNITS[key]}], got {value!r}")
    if x < 0.0:
        raise BeamFileError(
            f"{source}: '{key}' must be non-negative [{_UNITS[key]}], got {value!r}"
        )
    return x


def _name(data: Mapping[str, object], source: str, default: str) -> str:
    name = data.get("name", default)
    if not isinstance(name, str) or not name.strip():
        raise BeamFileError(f"{source}: 'name' must be a non-empty string, got {name!r}")
    if any(c in name for c in "/\\\0") or name.strip() in (".", ".."):
        raise BeamFileError(
            f"{source}: 'name' is used as a directory name: it cannot contain '/', '\\' or "
            f"a NUL character, nor be '.' or '..', got {name!r}"
        )
    return name.strip()


def beam_to_toml(beam: Beam) -> str:
    """The direct-form beam file of ``beam`` (floats written exactly, by ``repr``).

    Raises
    ------
    TypeError
        If ``beam`` is not a :class:`Beam`.
    ValueError
        If the beam has no hub inertia (beam files require it).
    """
    if not isinstance(beam, Beam):
        raise TypeError(f"beam must be a hubbeam.Beam, got {type(beam).__name__}")
    if beam.hub_inertia is None:
        raise ValueError("beam files need hub_inertia; this beam has none")
    lines = [
        f"name = {_toml_string(beam.name)}",
        f"length = {beam.length!r}  # [m]",
        f"EI = {beam.EI!r}  # [N m^2]",
        f"rho = {beam.rho!r}  # [kg/m]",
        f"offset = {beam.offset!r}  # [m]",
        f"hub_inertia = {beam.hub_inertia!r}  # [kg m^2]",
    ]
    if beam.tip_mass:
        lines.append(f"tip_mass = {beam.tip_mass!r}  # [kg]")
    if beam.tip_inertia:
        lines.append(f"tip_inertia = {beam.tip_inertia!r}  # [kg m^2]")
    if beam.damping != 0.0:
        d = beam.damping
        lines.append(
            f"damping = {list(d) if isinstance(d, tuple) else d!r}  # modal damping ratio"
        )
    if beam.hub_friction != (0.0, 0.0):
        lines.append(f"hub_friction = {list(beam.hub_friction)!r}  # [N m s/rad, N m]")

    return "\n".join(lines) + "\n"


#: The short escapes of a TOML basic string that :func:`_toml_string` writes.
_TOML_ESCAPES = {'"': '\\"', "\\": "\\\\", "\n": "\\n", "\t": "\\t"}


def _toml_string(s: str) -> str:
    """``s`` as a TOML basic string that reads back as ``s``.

    Quotation marks, backslashes, newlines and tabs get their short escapes, every other
    control character (U+0000 to U+001F, U+007F) ``\\uXXXX``, as TOML requires.
    """
    out = []
    for ch in s:
        if ch in _TOML_ESCAPES:
            out.append(_TOML_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'
