"""Algorithm 2 of the seed paper: the study's baseline, without human motion tracking (docs/design.md §13)."""
