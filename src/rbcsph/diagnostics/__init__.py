"""Diagnostics of a run: probes and gauges, the energy budget, the force budget and its recorder, the force
on an obstacle."""
