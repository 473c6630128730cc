"""Build the optional C kernels (``pdmp_cli/_kernels.c``); everything else is in pyproject.toml.

``optional=True``: without a C compiler pdmp still installs and runs its NumPy / plain-Python
reference paths (same results, slower long rollouts).
"""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "pdmp_cli._kernels",
            sources=["pdmp_cli/_kernels.c"],
            # No fused multiply-add: the kernels must do exactly the reference's arithmetic.
            extra_compile_args=["-O2", "-ffp-contract=off"],
            optional=True,
        )
    ]
)
