import numpy as np
import pytest

from sus.reference import sampled_data
from sus.simulation import simulate
from sus_plant.integrator import E_HALF, F1, F2, F3, E, Q, etd_coefficients
from sus_plant.model import HEAVE


def test_zero_decay_gives_classical_rk4_weights():
    c = etd_coefficients(np.zeros(1), 0.1)[:, 0]
    assert c[E] == 1.0 and c[E_HALF] == 1.0
    assert c[Q] == pytest.approx(0.05, rel=1e-13)
    for row in (F1, F2, F3):
        assert c[row] == pytest.approx(0.1 / 6, rel=1e-13)


def test_stiff_weights_match_closed_forms():
    h, z = 0.001, -1.0
    c = etd_coefficients(np.array([1000.0]), h)[:, 0]
    ez = np.exp(z)
    assert c[E] == pytest.approx(ez, rel=1e-15)
    assert c[Q] == pytest.approx(h * (np.exp(z / 2) - 1) / z, rel=1e-12)
    assert c[F1] == pytest.approx(h * (-4 - z + ez * (4 - 3 * z + z**2)) / z**3, rel=1e-10)
    assert c[F2] == pytest.approx(h * (2 + z + ez * (z - 2)) / z**3, rel=1e-10)
    assert c[F3] == pytest.approx(h * (-4 - 3 * z - z**2 + ez * (4 - z)) / z**3, rel=1e-10)


def test_rejects_bad_arguments():
    with pytest.raises(ValueError, match='decay rates must be finite and >= 0'):
        etd_coefficients(np.array([-1.0]), 0.001)
    with pytest.raises(ValueError, match='step_s must be > 0'):
        etd_coefficients(np.zeros(1), 0.0)


def test_plant_step_is_fourth_order(model, options, law, road):
    """Halving the integrator step divides the error against the reference by ~16."""
    reference = sampled_data(model, law('continuous_skyhook'), road('step'), 1.0)
    errors = []
    for substeps in (1, 2):
        run = simulate(model, law('continuous_skyhook'), road('step'), 1.0, substeps=substeps)
        errors.append(np.abs(run['body_acceleration'][:, HEAVE]
                             - reference['body_acceleration'][:, HEAVE]).max())
    assert errors[0] / errors[1] == pytest.approx(16.0, rel=0.3)
