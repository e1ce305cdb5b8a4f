"""--set option names: one line that points to the right block or the closest names."""

import pytest

from egrctl import EgrctlError
from egrctl.tuning import firmware_config, set_override
from egrctl.valve import default_valve


@pytest.fixture(scope="module")
def cfg():
    return firmware_config(default_valve(), "conventional")


def test_a_controller_name_points_to_its_block(cfg):
    with pytest.raises(EgrctlError, match=r"'conventional\.kp_A_per_pct' \(options of cascade: cascade\.") as e:
        set_override(cfg, "conventional.kp_A_per_pct", 4.0, "conventional")
    assert "proposed." not in str(e.value)


def test_a_misspelt_block_gets_close_matches(cfg):
    with pytest.raises(EgrctlError, match=r"did you mean proposed\.kp_A_per_pct"):
        set_override(cfg, "proposd.kp_A_per_pct", 4.0)


def test_an_option_of_another_controller_is_refused(cfg):
    with pytest.raises(EgrctlError, match="belongs to the proposed controller, not conventional"):
        set_override(cfg, "proposed.kp_A_per_pct", 4.0, "conventional")
