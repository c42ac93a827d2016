"""The default controller's rules beyond the paper, compiled: contacts and corner rows,
the contact barrier, the tangential escape, keep-right, slot relaxation and exchange,
detours, the pose estimator, ORCA rows, crowd and turning caps, the knot back-off and
the safety filter.

One small pure numba function per rule and a fleet-level function that loops inside
numba. Importing this package does not load numba; its modules do."""
