"""The paper's reduced vertical-plane model (eq 22-23) and its depth controller (33)-(44)."""
