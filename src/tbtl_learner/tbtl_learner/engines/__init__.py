"""Evaluation engines beyond this machine's processes (Ray); each engine is the only module importing its library."""
