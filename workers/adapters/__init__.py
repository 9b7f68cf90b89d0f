"""Adapters that run the reference EECBS, PBS, lacam3 and pibt2 programs behind the solver contract."""

from workers.adapters._common import ContractArgs, InputError
from workers.adapters._run import ADAPTER_KINDS, AdapterSpec, run_adapter

__all__ = ["ADAPTER_KINDS", "AdapterSpec", "ContractArgs", "InputError", "run_adapter"]
