# Cython declarations for reference.py (augmenting .pxd; see rigid_body.pxd).
cimport cython

@cython.locals(dt=double, hh=double, h6=double, t0=double, s1=double, s2=double, s3=double,
               a1=double, a2=double, a3=double, b1=double, b2=double, b3=double,
               c1=double, c2=double, c3=double, d1=double, d2=double, d3=double)
cpdef tuple propagate(motion, sigma, double t, double h, substeps=*)
