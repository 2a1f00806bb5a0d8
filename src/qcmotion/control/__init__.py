"""Qualitative control: repertoires of parameter sets, the controller that switches between
them at section crossings, scenarios, and the metastability (mean first-passage time) of
walking on rough terrain."""
