"""The paper's equations, compiled: eq. 1 attraction, eq. 2 neighbours, eq. 3 obstacles,
eq. 4 resultant, eqs. 5-8 dynamics and wheels, eq. 9 deadlock, eq. 10 feedback.

One small pure numba function per equation (scalars in, scalars out) and a fleet-level
function per equation that loops over robots or pairs inside numba. Importing this
package does not load numba; its modules do."""
