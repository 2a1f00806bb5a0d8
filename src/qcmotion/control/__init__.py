"""Qualitative control: repertoires of parameter sets, the controller that switches between
them at section crossings, scenarios, and the metastability (mean first-passage time) of
walking on rough terrain.

The public verbs are re-exported here: :class:`RepertoireSpec`,
:func:`build_repertoire`, :func:`load_repertoire`, :func:`default_spec`,
:func:`default_repertoire`, :func:`cached_repertoire`, :class:`Repertoire`,
:class:`GaitAttractor`, and the controller's :class:`Goal` and
:class:`QualitativeController` (``controller``; scenarios in ``scenarios`` / ``compare``,
metastability in ``metastability`` / ``mfpt_chain`` / ``rough``). The repertoire's modules:
``spec`` (what a repertoire computes), ``gaits`` (one set's attractors), ``matching``
(global ids), ``sampling`` (basin samples, direct-method labels), ``tipping``,
``rep_store`` (the partial store), ``build_tasks`` / ``build`` (the build),
``rep_dataset`` (the stored variables), ``repertoire`` (the :class:`Repertoire` view).
"""

from qcmotion.control.controller import Goal, QualitativeController
from qcmotion.control.gaits import FEATURES, GaitAttractor
from qcmotion.control.repertoire import (
    Repertoire,
    build_repertoire,
    cached_repertoire,
    default_repertoire,
    default_spec,
    load_repertoire,
)
from qcmotion.control.spec import RepertoireSpec

__all__ = ["RepertoireSpec", "Repertoire", "GaitAttractor", "FEATURES", "build_repertoire",
           "load_repertoire", "default_spec", "default_repertoire", "cached_repertoire", "Goal",
           "QualitativeController"]
