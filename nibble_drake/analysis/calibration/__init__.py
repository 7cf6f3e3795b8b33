"""Calibration to measured facts (issue 26): the facts and the prior as data, and the fast
evaluation of each fact on a vehicle.

This room holds :mod:`~.facts` (the ``nibble-facts/1`` file format, its loader and the
built-in thesis facts ``load_facts("thesis")``), :mod:`~.priors` (the ``nibble-priors/1``
format: each calibratable vehicle parameter's plausible range, uncertainty class and
reason; ``load_priors("f150")``) and :mod:`~.evaluate` (the model's value of each fact on
the fast paths only: harmonic balance on the linearised vehicle for the road facts, the
describing-function / linearised steering rig for eq. 5.6; never the time domain). Built
on these: :mod:`~.identify` (fit coordinates and identifiability), :mod:`~.select` (which
parameters a screened fit fits), :mod:`~.fit` (the ``calibrate`` command's fit),
:mod:`~.overlay` (the vehicle overlay it writes; the built-in ``f150-calibrated`` is one)
and :mod:`~.check` (``calibrate-check``, the blind check on hidden truth vehicles).

Direction: it may import the foundation modules, :mod:`nibble_drake.systems`,
:mod:`nibble_drake.diagrams` and the analysis rooms ``signals``, ``linear``,
``periodic``, ``time_domain``, ``identification`` (the rig's describing-function
resonance) and ``studies`` (the vehicle parameter names and how a changed vehicle is
made); never ``gap`` or the commands, and no other room imports it except the commands.
"""
