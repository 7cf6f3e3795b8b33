"""Identification: the steering friction fitted to the measured resonance law (eq. 5.6).

This room holds :mod:`~.rig_response` (the describing-function response of the steering
modal-test rig and its resonance), :mod:`~.identify_steering` (the fit of the Iwan element
and ``python -m nibble_drake.analysis.identification.identify_steering``) and
:mod:`~.backbone` (the time-domain resonance per force level). Both of the last two use
``rig_response`` and ``identify_steering`` uses ``backbone``, never the reverse: no circle.
It may import the foundation modules, :mod:`nibble_drake.systems`,
:mod:`nibble_drake.diagrams` and the analysis rooms ``signals``, ``linear``, ``periodic``
and ``time_domain``; the commands use it, and of the other analysis rooms only ``gap``
imports it (the forward model of a modal run is :func:`~.identify_steering.rig_linear_model`).
"""
