"""banner names the device a run really uses, and refuses one the machine lacks."""

import pytest


def test_banner_prints_the_device_it_is_given_with_torch_version(capsys):
    import torch

    from curriculum.common.device import banner

    line = banner("ch1.1-bc", device="cpu")
    printed = capsys.readouterr().out.strip()
    assert printed == line
    assert "ch1.1-bc" in line and "device cpu" in line
    assert torch.__version__ in line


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


def test_tune_cpu_gives_one_thread_and_flushes_denormals_only_on_cpu():
    import subprocess
    import sys

    # A fresh interpreter: both settings are process-wide. Another device first, which
    # must leave the process as it was, then cpu in the same process.
    probe = (
        "import torch\n"
        "from curriculum.common.device import tune_cpu\n"
        "tiny = torch.tensor([1e-40])\n"
        "for device in ('meta', 'cpu'):\n"
        "    tune_cpu(device)\n"
        "    print(torch.get_num_threads(), float(tiny * 1.0))\n"
    )
    other, cpu = (
        line.split()
        for line in subprocess.run(
            [sys.executable, "-c", probe],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.splitlines()
    )
    assert other[1] != "0.0"  # another device: the process is left as it was
    assert cpu == ["1", "0.0"]  # one thread; a denormal times one is flushed to zero
