"""State estimation (EST_TYPE 1): pure code, no sockets, no clocks. ``ins_ekf`` the filter,
``samples`` the checked sensor records, ``estimator`` the autopilot's use of them."""
