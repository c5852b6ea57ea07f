"""banner names the device a run really uses, and refuses one the machine lacks."""

import pytest


def test_banner_prints_the_device_it_is_given_with_torch_version_and_threads(capsys):
    import torch

    from curriculum.common.device import banner

    line = banner("ch1.1-bc", device="cpu")
    printed = capsys.readouterr().out.strip()
    assert printed == line
    assert "ch1.1-bc" in line and "device cpu" in line
    assert (
        torch.__version__ in line and f"{torch.get_num_threads()} cpu threads" in line
    )


def test_banner_refuses_an_unknown_device():
    from curriculum.common.device import banner

    with pytest.raises(SystemExit, match="unknown device 'tpu'"):
        banner("run", device="tpu")


def test_banner_refuses_a_device_this_machine_lacks():
    import torch

    if torch.cuda.is_available():
        pytest.skip("needs a machine without cuda")
    from curriculum.common.device import banner

    with pytest.raises(SystemExit, match="'cuda' is not available"):
        banner("run", device="cuda")
