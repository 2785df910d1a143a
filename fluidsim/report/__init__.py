"""Reports built from results files only (never imports runner, solvers or kernels)."""
