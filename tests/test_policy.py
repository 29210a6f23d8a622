"""The shared precision vocabulary (hubbeam.policy) and its use by every planner."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from hubbeam import brunovsky, minimum_energy, rest_to_rest, steer
from hubbeam.beam import lab_arm
from hubbeam.model import HubBeam
from hubbeam.policy import MAX_BITS, Precision, bit_schedule, parse_precision


@pytest.mark.parametrize(
    "value, mode, bits, label",
    [
        ("auto", "auto", None, "auto"),
        ("float64", "float64", None, "float64"),
        ("exact", "exact", None, "exact"),
        (256, "bits", 256, "arb256"),
        (np.int64(128), "bits", 128, "arb128"),
        ("arb512", "bits", 512, "arb512"),
    ],
)
def test_vocabulary(value, mode, bits, label):
    p = parse_precision(value)
    assert (p.mode, p.bits, p.label) == (mode, bits, label)
    assert parse_precision(p.label if mode == "bits" else p) == p  # labels read back


@pytest.mark.parametrize("bad", ["double", "", "arb", True, 52, 2**21, 1.5, None, "arbx"])
def test_bad_precision_names_the_argument(bad):
    if bad == "arb":  # a deprecated alias, not an error
        with pytest.warns(DeprecationWarning):
            assert parse_precision(bad) == Precision("exact")
        return
    with pytest.raises(ValueError, match="precision"):
        parse_precision(bad)


def test_bit_schedule_doubles_to_the_cap():
    s = bit_schedule(200)
    assert s[0] == 256 and all(b == 2 * a for a, b in itertools.pairwise(s))
    assert s[-1] <= MAX_BITS < 2 * s[-1]
    assert bit_schedule(10 * MAX_BITS) == [10 * MAX_BITS]  # one attempt, never none


@pytest.mark.parametrize("bad", ["multiprecisionx", 40, "fast"])
def test_every_planner_refuses_the_same_bad_values(bad):
    model = HubBeam(lab_arm(), 2)
    x0 = model.state()
    x1 = model.state(theta=0.5)
    calls = [
        lambda: steer(model, x0, x1, 0.0, 2.0, precision=bad),
        lambda: minimum_energy(model, x0, x1, 0.0, 2.0, precision=bad),
        lambda: brunovsky(model, precision=bad),
    ]
    for call in calls:
        with pytest.raises(ValueError, match="precision"):
            call()


def test_exact_and_bits_mean_the_same_across_planners():
    model = HubBeam(lab_arm(), 2)
    m = rest_to_rest(model, 0.5, 2.0, precision="exact")
    assert m.precision.startswith("arb")  # float64 skipped
    assert rest_to_rest(model, 0.5, 2.0, precision=m.precision).precision == m.precision
    g = minimum_energy(model, model.state(), model.state(theta=0.5), 0.0, 2.0, precision=256)
    assert g.precision == "arb256"
    assert brunovsky(model, precision="exact").precision == "exact"
    with pytest.raises(ValueError, match="float64"):
        brunovsky(model, precision="float64")


@pytest.mark.parametrize(
    ("args", "word"),
    [
        (("foo",), "mode"),
        (("arb", 10), "mode"),
        ((1,), "mode"),
        (("bits", 10), "bits"),
        (("bits", -1), "bits"),
        (("bits", None), "bits"),
        (("bits", True), "bits"),
        (("bits", 2**21), "bits"),
        (("auto", 256), "bits"),
    ],
)
def test_precision_outside_the_vocabulary_is_refused(args, word):
    # Precision('foo') once passed through steer as arb256
    with pytest.raises(ValueError, match=word):
        Precision(*args)
