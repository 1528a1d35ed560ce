"""A policy module that raises on import (tests/test_policy_hostile.py): a 4xx, never a 500."""

raise RuntimeError("this policy module is broken\nand says so on two lines")
