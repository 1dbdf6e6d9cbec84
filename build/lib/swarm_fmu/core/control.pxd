# Cython declarations for control.py (augmenting .pxd; see rigid_body.pxd).
cimport cython

@cython.locals(lin=double, term=double, al=double, ep=double,
               g1=double, g2=double, g3=double, d1=double, d2=double, d3=double,
               j11=double, j12=double, j13=double, j21=double, j22=double, j23=double,
               j31=double, j32=double, j33=double, w1=double, w2=double, w3=double,
               h1=double, h2=double, h3=double, e1=double, e2=double, e3=double,
               b1=double, b2=double, b3=double, c1=double, c2=double, c3=double)
cpdef tracking(p, sigma, omega, sigma_d, omega_d, omega_dot_d)

@cython.locals(y=double)
cpdef double _switch(double x, double width)

@cython.locals(s1=double, s2=double, s3=double, q1=double, q2=double, q3=double, g=double,
               bl=double, x1=double, x2=double, x3=double, j11=double, j12=double, j13=double,
               j21=double, j22=double, j23=double, j31=double, j32=double, j33=double,
               f1=double, f2=double, f3=double, c1=double, c2=double, c3=double)
cpdef tuple torque(p, tr, double K, S, double Phi)
