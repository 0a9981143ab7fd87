"""Gain tuning with Optuna (the ``tune`` extra): studies, the fair-comparison protocol, records.

The studies and their storage, the protocol that tunes every controller with the same effort,
its record, and the tuned file the best gains go to (docs/tuning.md).
"""
