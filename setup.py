"""The compiled kernels (Cython), built by ``pip install`` (see ``pyproject.toml``).

Floating point: no contraction into FMA and no fast-math, so every kernel computes the same
floats, operation by operation, as the readable statement of its step (``-fno-math-errno`` only
lets ``sqrt`` be one instruction: errno is never read); ``-fwrapv`` gives the hashes' int64
arithmetic its wrap-around.
"""

import os

import numpy as np
from Cython.Build import cythonize
from setuptools import Extension, setup

#: One module per concern, beside the module whose step it serves (see icr_opt/_kernels.py).
KERNELS = (
    "_hull_kernels",
    "_smallhull",
    "_patch_kernels",
    "_zone_kernels",
    "_lp_kernels",
    "_growth_kernels",
)

FLAGS = ["-O3", "-g0", "-ffp-contract=off", "-fno-math-errno", "-fwrapv"]

extensions = [
    Extension(
        f"icr_opt.{name}",
        [f"icr_opt/{name}.pyx"],
        include_dirs=[np.get_include()],
        define_macros=[("NPY_NO_DEPRECATED_API", "NPY_1_7_API_VERSION")],
        extra_compile_args=FLAGS,
        language="c++",
    )
    for name in KERNELS
]

setup(
    # the modules compile in parallel, one per CPU
    options={"build_ext": {"parallel": os.cpu_count() or 1}},
    ext_modules=cythonize(
        extensions,
        compiler_directives={
            "language_level": 3,
            "boundscheck": False,
            "wraparound": False,
            "cdivision": True,
            "initializedcheck": False,
        },
        nthreads=os.cpu_count() or 1,
    ),
)
