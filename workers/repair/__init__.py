"""Map repair: fewest flips to one connected free component with a bounded obstacle count."""
from workers.repair._repair import repair_map
from workers.repair._result import RepairError, RepairResult

__all__ = ["repair_map", "RepairResult", "RepairError"]
