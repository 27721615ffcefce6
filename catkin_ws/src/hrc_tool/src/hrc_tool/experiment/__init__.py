"""Evaluation: session logs and metrics, prediction scoring, lockstep runs."""
