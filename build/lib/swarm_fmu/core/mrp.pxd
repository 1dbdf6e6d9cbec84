# Cython declarations for mrp.py (augmenting .pxd; see rigid_body.pxd).
cimport cython

cpdef double norm2(s)

@cython.locals(n2=double)
cpdef tuple shadow(s)

@cython.locals(n=double)
cpdef double principal_angle(s)

@cython.locals(s1=double, s2=double, s3=double, n2=double, d=double, a=double, b=double)
cpdef tuple dcm(s)

@cython.locals(r1=double, r2=double, r3=double, b1=double, b2=double, b3=double, nr=double,
               nb=double, den=double, cr=double, cb=double, x1=double, x2=double, x3=double, n=double)
cpdef tuple relative(s_BN, s_RN)

@cython.locals(s1=double, s2=double, s3=double, w1=double, w2=double, w3=double, n2=double,
               sw=double, c=double)
cpdef tuple G_times(s, w)

@cython.locals(s1=double, s2=double, s3=double, v1=double, v2=double, v3=double, n2=double,
               sv=double, c=double, k=double)
cpdef tuple Ginv_times(s, v)

@cython.locals(s1=double, s2=double, s3=double, d1=double, d2=double, d3=double, w1=double,
               w2=double, w3=double, ssd=double, sw=double, dw=double)
cpdef tuple Gdot_times(s, sdot, w)
