# cython: language_level=3
"""Raw data of numpy arrays handed to the compiled kernels, checked (declarations only)."""

cimport numpy as cnp


cdef inline unsigned char* bool_data(object a) except? NULL:
    """The data of a C-contiguous numpy bool array (written in place by the kernels)."""
    cdef cnp.ndarray x = <cnp.ndarray?>a
    if cnp.PyArray_TYPE(x) != cnp.NPY_BOOL or not cnp.PyArray_IS_C_CONTIGUOUS(x):
        raise ValueError("expected a C-contiguous bool array")
    return <unsigned char*>cnp.PyArray_DATA(x)
