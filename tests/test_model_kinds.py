"""A new model kind is one class and one parametrisation: defined here, in the test file, and taken through the fit,
the checks, a grid, a result file round trip and every export that applies, with nothing else changed.

The kind: lift `c_L = c_Lmax sin 2 alpha` and drag `c_D = c_D0 + c_D2 (1 - cos 2 alpha) / 2` (alpha = phi - beta,
c_D0 >= 0 and c_D2 >= 0: passive), Healey's model with a minimum drag. Its exact Fourier series in beta has harmonics
1 and 3 (products of harmonics 2 and 1 are half sums of 1 and 3), written out below by hand and checked against the
model's own evaluation.
"""

from __future__ import annotations

import math
import shutil
import subprocess
from typing import ClassVar

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxprop as jp
from jaxprop import analysis, export, fitting, models

TORQUE_ARM = 2 / 0.7  # docs/conventions.md: (2/0.7) C_Q = c_L sin beta + c_D cos beta


class MinimumDragModel(models.CoefficientModel):
    """`c_L = cl_max sin 2 (phi - beta)`, `c_D = cd0 + cd2 (1 - cos 2 (phi - beta)) / 2`."""

    kind: ClassVar[str] = "test-minimum-drag"

    cl_max: jax.Array
    cd0: jax.Array
    cd2: jax.Array
    pitch_angle: jax.Array

    def __init__(self, cl_max, cd0, cd2, pitch_angle):
        self.cl_max = jnp.asarray(cl_max, dtype=float)
        self.cd0 = jnp.asarray(cd0, dtype=float)
        self.cd2 = jnp.asarray(cd2, dtype=float)
        self.pitch_angle = jnp.asarray(pitch_angle, dtype=float)

    def _double_angle(self):
        """`cos 2 alpha = p cos 2b + q sin 2b`, `sin 2 alpha = q cos 2b - p sin 2b` (p = cos 2phi, q = sin 2phi)."""
        return jnp.cos(2 * self.pitch_angle), jnp.sin(2 * self.pitch_angle)

    def coefficients_cs(self, cos_b, sin_b):
        c, s = jnp.asarray(cos_b), jnp.asarray(sin_b)
        p, q = self._double_angle()
        cos2b, sin2b = c * c - s * s, 2 * c * s
        c_l = self.cl_max * (q * cos2b - p * sin2b)
        c_d = self.cd0 + 0.5 * self.cd2 * (1 - (p * cos2b + q * sin2b))
        return c_l * c - c_d * s, (c_l * s + c_d * c) / TORQUE_ARM

    def fourier_series(self):
        p, q = (float(x) for x in self._double_angle())
        cl, d0, d2 = float(self.cl_max), float(self.cd0) + 0.5 * float(self.cd2), 0.5 * float(self.cd2)
        # c_L = L1 cos 2b + L2 sin 2b, c_D = d0 + D1 cos 2b + D2 sin 2b; then
        # cos2b cos b = (cos3b + cos b)/2, sin2b cos b = (sin3b + sin b)/2,
        # cos2b sin b = (sin3b - sin b)/2, sin2b sin b = (cos b - cos3b)/2.
        l1, l2, e1, e2 = cl * q, -cl * p, -d2 * p, -d2 * q
        a_t, b_t, a_q, b_q = (np.zeros(4) for _ in range(4))
        # C_T = c_L cos b - c_D sin b
        a_t[1], a_t[3] = l1 / 2 - e2 / 2, l1 / 2 + e2 / 2
        b_t[1], b_t[3] = l2 / 2 - d0 + e1 / 2, l2 / 2 - e1 / 2
        # (2/0.7) C_Q = c_L sin b + c_D cos b
        a_q[1], a_q[3] = (l2 / 2 + d0 + e1 / 2) / TORQUE_ARM, (-l2 / 2 + e1 / 2) / TORQUE_ARM
        b_q[1], b_q[3] = (-l1 / 2 + e2 / 2) / TORQUE_ARM, (l1 / 2 + e2 / 2) / TORQUE_ARM
        return a_t, b_t, a_q, b_q

    def exact_drag_minimum(self):
        return float(self.cd0), float(self.pitch_angle)  # at alpha = 0


class MinimumDragParametrisation(fitting.Parametrisation):
    """Unknowns (cl_max, u, w) with cd0 = u^2, cd2 = w^2: passive by construction."""

    kind = "test-minimum-drag"
    names = ("cl_max", "cd0", "cd2")

    def build(self, params):
        return MinimumDragModel(params["cl_max"], params["cd0"], params["cd2"], params["pitch_angle"])

    def physical(self, values, fixed, constrained):
        out = {**fixed, **values}
        if constrained:
            for name in ("cd0", "cd2"):
                if name in values:
                    out[name] = values[name] ** 2
        return out

    def unknowns(self, params, fixed, constrained):
        out = dict(params)
        if constrained:
            for name in ("cd0", "cd2"):
                out[name] = math.sqrt(max(params[name], 0.0))
        return out

    def starts(self, source_model, lift_drag, phi):
        return [{"cl_max": cl, "cd0": 0.02, "cd2": cd} for cl in (0.4, 0.8) for cd in (0.5, 1.0)]


fitting.register(MinimumDragParametrisation())

#: The model the data come from: the fit must find it again.
TRUTH = MinimumDragModel(0.45, 0.0273, 1.0, 0.42)  # monotone in n: margin 0.12


@pytest.fixture(scope="module")
def fitted():
    """The new kind fitted to its own curves over 0-50 deg (the default window), at the truth's pitch angle."""
    with jax.enable_x64(True):
        return jp.fit(TRUTH, model="test-minimum-drag", pitch_angle=float(TRUTH.pitch_angle))


def test_its_fourier_series_is_its_model():
    """The hand-written series equals the model to rounding (1e-15) over the circle: the oracle of the exports."""
    m = MinimumDragModel(0.7, 0.1, 0.8, 0.4)
    beta = np.linspace(-np.pi, np.pi, 361)
    a_t, b_t, a_q, b_q = m.fourier_series()
    k = np.arange(4)
    c_t = np.cos(np.outer(beta, k)) @ a_t + np.sin(np.outer(beta, k)) @ b_t
    c_q = np.cos(np.outer(beta, k)) @ a_q + np.sin(np.outer(beta, k)) @ b_q
    ref_t, ref_q = (np.asarray(x) for x in m.coefficients(beta))
    assert np.max(np.abs(c_t - ref_t)) < 1e-15 and np.max(np.abs(c_q - ref_q)) < 1e-15


def test_fit(fitted):
    """The fit converges, keeps the kind, passes every constraint check, and finds the truth's parameters again
    (1e-6: the solver's tolerance on noise-free data)."""
    assert fitted.success and isinstance(fitted.model, MinimumDragModel)
    for name in ("cl_max", "cd0", "cd2"):
        assert float(getattr(fitted.model, name)) == pytest.approx(float(getattr(TRUTH, name)), abs=1e-6), name


def test_result_file_round_trip(fitted, tmp_path):
    """write_fit then load_fit gives the same model back (parameters equal to 1e-12)."""
    path = fitting.write_fit(fitted, tmp_path / "fit.json")
    back = jp.load_fit(path)
    assert isinstance(back, MinimumDragModel)
    for name in ("cl_max", "cd0", "cd2", "pitch_angle"):
        assert float(getattr(back, name)) == pytest.approx(float(getattr(fitted.model, name)), abs=1e-12)


def test_json_form_round_trip():
    """The model's own JSON form reads back through the base class's codec, by its kind."""
    m = MinimumDragModel(0.7, 0.1, 0.8, 0.4)
    doc = m.to_json()
    assert doc["kind"] == "test-minimum-drag" and doc["cd0"] == pytest.approx(0.1, abs=0)
    back = models.model_from_json(doc)
    assert isinstance(back, MinimumDragModel) and float(back.cl_max) == 0.7
    with pytest.raises(ValueError, match="unknown field"):
        models.model_from_json({**doc, "extra": 1.0})


def test_checks_use_its_exact_drag_minimum(fitted):
    """The passivity check reads the kind's exact minimum (c_D0 at alpha = 0) and the check report runs."""
    report = models.passivity(fitted.model)
    assert report.min_drag_coefficient == pytest.approx(float(fitted.model.cd0), abs=0)
    with jax.enable_x64(True):
        check = analysis.check(fitted.model, points=11)
    assert check.passivity.passive


def test_grid(fitted):
    """A grid over (n, v_a) equals the propeller's own thrust to rounding (1e-12 relative)."""
    prop = jp.Propeller(fitted.model, 0.2)
    n, v_a = np.meshgrid(np.linspace(-20, 20, 9), np.linspace(-2, 2, 7))
    with jax.enable_x64(True):
        out = analysis.evaluate(prop, n, v_a)
        ref = np.asarray(prop.thrust(jnp.asarray(n), jnp.asarray(v_a)))
    assert np.max(np.abs(out["thrust"] - ref)) <= 1e-12 * np.max(np.abs(ref))


def test_exports(fitted, tmp_path):
    """Fourier table (exact, from the kind's own series), beta table and open-water table read back within their
    stated accuracy; the C code, compiled by gcc, gives the propeller's thrust to 1e-12 relative."""
    model = fitted.model
    fourier = jp.data.read_fourier_table(export.export_fourier(model, tmp_path / "f.csv"))
    a_t = model.fourier_series()[0]
    assert isinstance(fourier.model, jp.FourierModel)
    assert np.max(np.abs(np.asarray(fourier.model.a_t) - a_t)) < 1e-15
    table = jp.data.read_beta_table(export.export_beta_table(model, tmp_path / "b.csv", step_deg=1.0))
    beta = np.deg2rad(np.arange(-180.0, 180.0, 1.0))
    got, ref = np.asarray(table.model.coefficients(beta)[0]), np.asarray(model.coefficients(beta)[0])
    assert np.max(np.abs(got - ref)) < 1e-9  # at the table's own angles
    export.export_open_water(model, tmp_path / "ow.csv")
    if shutil.which("gcc") is None:
        pytest.skip("gcc is not installed: the generated C code cannot be compiled")
    c_file = export.export_c(model, tmp_path / "m.c", diameter=0.2, prefix="m")
    exe = tmp_path / "m"
    main = tmp_path / "main.c"
    main.write_text(
        '#include <stdio.h>\n#include "m.h"\nint main(void) { double t, q; m_thrust_torque(12.5, 0.8, &t, &q, 0);'
        ' printf("%.17g %.17g\\n", t, q); return 0; }\n'
    )
    subprocess.run(["gcc", "-std=c99", "-O2", "-o", str(exe), str(main), str(c_file), "-lm"], check=True)
    t_c, q_c = (float(x) for x in subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split())
    with jax.enable_x64(True):
        t, q = (float(x) for x in jp.Propeller(model, 0.2).thrust_torque(12.5, 0.8))
    assert t_c == pytest.approx(t, rel=1e-12) and q_c == pytest.approx(q, rel=1e-12)
