"""Algorithm 2 of the seed paper: the study's baseline, without human motion tracking (SPEC 3.5)."""
