"""What a diagnosis says to an engineer: the verdict text, the figures and the page.

Holds the plain-text verdict shared by the command line and the page (:mod:`~.verdict`),
the per-channel figures and ``diagnosis.json`` (:mod:`~.figures`) and the one
self-contained HTML page (:mod:`~.html`). It reads a
:class:`~nibble_drake.analysis.gap.fit.diagnose.Diagnosis` (its public fields, never a
private one). Fourth room of ``analysis/gap``, beside ``plan``: it may import ``io``,
``model`` and ``fit``; never ``plan`` (they do not import each other) or ``checks``.
"""
