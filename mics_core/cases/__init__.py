"""Case builders: each turns a plain case definition into grid, boundaries, state and particles."""
