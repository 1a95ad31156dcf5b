"""Backend selection: `auto` falls back to the CPU, `cuda` without a GPU is a clear error."""
import os

import pytest

from mpsflow import _core
from mpsflow.runner import RunError, choose_backend


def test_auto_picks_a_usable_backend():
    assert choose_backend("auto") == ("cpu" if _core.cuda_unavailable_reason() else "cuda")


@pytest.mark.skipif(not _core.cuda_unavailable_reason(), reason="a GPU is usable here")
def test_cuda_without_gpu_names_the_reason():
    with pytest.raises(RunError, match="no usable GPU"):
        choose_backend("cuda")


def test_unknown_backend():
    with pytest.raises(RunError, match="allowed values are cpu, cuda, auto"):
        choose_backend("opencl")


@pytest.mark.skipif(os.environ.get("MPSFLOW_CUDA") != "ON", reason="MPSFLOW_CUDA=ON not requested (CI sets it)")
def test_cuda_backend_was_built():
    assert "built without" not in _core.cuda_unavailable_reason()
