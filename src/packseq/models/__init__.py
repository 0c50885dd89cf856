"""Order-model families behind one interface (see :mod:`packseq.models.base`)."""

from packseq.models.base import OrderModel, available, get, register

__all__ = ["OrderModel", "available", "get", "register"]
