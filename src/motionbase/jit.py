"""The options every compiled kernel of the library is built with (``numba.njit(**JIT)``).

``nogil``: the kernels release the GIL (the live loop's threads run them side by side); ``cache``: they
are kept on disk between processes (``motionbase compile`` fills that cache before a ride);
``error_model="numpy"``: a division by zero gives ``inf``/``nan`` as numpy does, which the kernels'
callers test, instead of raising inside compiled code.
"""

JIT = {"nogil": True, "cache": True, "error_model": "numpy"}
