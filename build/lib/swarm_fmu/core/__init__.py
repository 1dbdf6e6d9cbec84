"""The pure attitude core: MRP algebra, rigid-body dynamics, sliding manifolds, the control law.

Plain Python floats and tuples throughout (3-vectors are 3-tuples, matrices tuples of rows):
on 3-vectors this is ~10x faster than small numpy arrays, and it lets the FMUs carry the core
with no third-party dependency. Nothing here imports pythonfmu, fmpy or numpy.
"""
