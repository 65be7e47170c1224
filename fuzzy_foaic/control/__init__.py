"""The control layer: the strategy interface, its registry, and the parts of the six laws.

Pure arithmetic on forces and offsets: nothing here imports a simulator.
"""

from .builtin_laws import BUILTINS, AdmittanceStrategy, BuiltinLaw, StrategyConfig
from .interface import Strategy, StrategyFactory, signals_of
from .params import Validated, param
from .registry import available, register, resolve

__all__ = [
    "BUILTINS",
    "AdmittanceStrategy",
    "BuiltinLaw",
    "Strategy",
    "StrategyConfig",
    "StrategyFactory",
    "Validated",
    "available",
    "param",
    "register",
    "resolve",
    "signals_of",
]
