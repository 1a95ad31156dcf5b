"""mpsflow: semi-implicit MPS for violent free-surface flows on CPUs and NVIDIA GPUs.

    import mpsflow
    summary = mpsflow.run("case.toml", out="results/tank", overrides=["time.end=0.5"])
"""
from .case import CaseError, load_case

__version__ = "0.1.0"
__all__ = ["CaseError", "load_case", "run", "__version__"]


def run(*args, **kwargs):
    from .run import run as _run
    return _run(*args, **kwargs)


run.__doc__ = "Run a case into a result folder and return the summary (see mpsflow.run.run)."
