"""A synthetic RGB-D renderer of the paper's tabletop tasks, with ground truth (pure numpy/OpenCV)."""

from procmem.core.sim.scenario import SCENARIOS
from procmem.core.sim.simulation import EPOCH_NS, SimConfig, Simulation

__all__ = ["EPOCH_NS", "SCENARIOS", "SimConfig", "Simulation"]
