"""The SimPy world: radio medium, kinematics, robot processes. The only
package that imports simpy."""

from .simulation import AVAILABLE_ALGORITHMS, AlgorithmUnavailable, run_world

__all__ = ["AVAILABLE_ALGORITHMS", "AlgorithmUnavailable", "run_world"]
