# Cython declarations for rigid_body.py (an augmenting .pxd: the .py stays plain Python and is
# the oracle; these only give the compiled build C doubles for the locals of the hot path).
cimport cython

@cython.locals(j11=double, j12=double, j13=double, j21=double, j22=double, j23=double,
               j31=double, j32=double, j33=double, i11=double, i12=double, i13=double,
               i21=double, i22=double, i23=double, i31=double, i32=double, i33=double,
               s1=double, s2=double, s3=double, w1=double, w2=double, w3=double,
               h1=double, h2=double, h3=double, r1=double, r2=double, r3=double,
               n2=double, sw=double, c=double)
cpdef tuple derivatives(body, sigma, omega, torque)

@cython.locals(s1=double, s2=double, s3=double, w1=double, w2=double, w3=double, hh=double,
               a1=double, a2=double, a3=double, b1=double, b2=double, b3=double,
               c1=double, c2=double, c3=double, d1=double, d2=double, d3=double,
               e1=double, e2=double, e3=double, g1=double, g2=double, g3=double,
               p1=double, p2=double, p3=double, q1=double, q2=double, q3=double, h6=double)
cpdef tuple rk4_step(body, sigma, omega, torque, double h)

@cython.locals(n2=double)
cpdef tuple switch_to_shadow(sigma)

@cython.locals(dt=double)
cpdef tuple propagate(body, sigma, omega, torque, double h, substeps=*)
