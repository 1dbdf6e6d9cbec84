# Cython declarations for sliding.py (augmenting .pxd; see rigid_body.pxd).
cimport cython

@cython.locals(ax=double, p=double, r1=double, r2=double)
cpdef tuple sig_dsig(double x, double alpha, double eps)
