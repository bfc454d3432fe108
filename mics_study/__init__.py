"""mics_study — validated YAML study specs, sweeps, resumable fan-out and tidy result tables."""
