"""Pure physics of the simulated quadrotor (no sockets, no clocks).

``plant.Plant`` is the API; underneath, compiled kernels over flat float64 arrays
(``layout``): ``rigid_body`` (eq. 1, quaternion attitude), ``motors`` (eq. 7, limits, lag),
``aerodynamics`` (eq. 4), ``tether`` (constraint model and eq. 5-6), ``ground``, and
``integrator`` (forces assembled, RK4, drift correction, ground contact).
"""
