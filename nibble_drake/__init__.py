"""nibble_drake: steering nibble from tire nonuniformity, on Drake's systems framework.

Predicts and explains the first-order torsional vibration of a steering wheel
excited by tire nonuniformity (mass imbalance, run-out, force variation)
through the suspension, tie rods and rack: models (``systems``), assembled
Diagrams (``diagrams``) and studies (``analysis``); the ``nibble-drake``
command line wraps them.
"""

__version__ = "0.1.0"
