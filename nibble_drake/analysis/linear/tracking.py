"""Following a mode across a parameter: :func:`mac` and :func:`track_modes`."""

import dataclasses as dc

import numpy as np

from nibble_drake.analysis.linear.modal import ModalResult


# --------------------------------------------------------------------------- MAC, tracking
def mac(phi1, phi2):
    """Modal assurance criterion ``|phi1^H phi2|^2 / ((phi1^H phi1)(phi2^H phi2))``.

    Vectors give a float in [0, 1]; matrices (shapes as columns) give the MAC matrix
    ``[i, j] = MAC(phi1[:, i], phi2[:, j])``. Invariant to complex scaling of either.
    """
    a, b = np.asarray(phi1), np.asarray(phi2)
    vec = a.ndim == 1 and b.ndim == 1
    a2, b2 = (a[:, None] if a.ndim == 1 else a), (b[:, None] if b.ndim == 1 else b)
    if a2.shape[0] != b2.shape[0]:
        raise ValueError("mode shapes must have the same length")
    num = np.abs(a2.conj().T @ b2) ** 2
    den = np.real(np.sum(a2.conj() * a2, axis=0))[:, None] * np.real(
        np.sum(b2.conj() * b2, axis=0))[None, :]
    out = np.divide(num, den, out=np.zeros_like(num), where=den > 0)
    return float(out[0, 0]) if vec else out


@dc.dataclass
class ModeTrack:
    """A mode followed across a parameter.

    Attributes:
        indices: the chosen mode index in each mode set.
        modes: the chosen :class:`Mode` objects.
        frequencies_hz, damping_ratios, labels: per parameter value.
        mac_to_previous: MAC between neighbours (length len(sets) - 1).
    """

    indices: list
    modes: list
    frequencies_hz: np.ndarray
    damping_ratios: np.ndarray
    labels: list
    mac_to_previous: np.ndarray

    @property
    def min_mac(self):
        return float(self.mac_to_previous.min()) if self.mac_to_previous.size else 1.0


def _mode_list(s):
    return list(s.modes) if isinstance(s, ModalResult) else list(s)


def track_modes(mode_sets, reference, *, coordinates=None, frequency_weight=1.0):
    """Follow one mode through a sequence of mode sets by MAC and frequency proximity.

    Args:
        mode_sets: sequence of :class:`ModalResult` or lists of :class:`Mode`.
        reference: index into the first set, or a label (or dominant group/coordinate).
        coordinates: optional state indices the MAC is computed on (default: all).
        frequency_weight: candidates score ``MAC / (1 + w |f - f_prev| / f_prev)``.

    Returns:
        :class:`ModeTrack`.
    """
    sets = [_mode_list(s) for s in mode_sets]
    if not sets or not sets[0]:
        raise ValueError("track_modes needs at least one non-empty mode set")
    if isinstance(reference, int | np.integer):
        current = sets[0][int(reference)]
    else:
        matches = [m for m in sets[0]
                   if reference in (m.label, m.dominant_group, m.dominant_coordinate)]
        if not matches:
            raise ValueError(f"no mode labelled '{reference}' in the first set")
        current = matches[0]
    sel = slice(None) if coordinates is None else np.asarray(coordinates, int)
    chosen, macs = [current], []
    for modes_k in sets[1:]:
        best, best_score, best_mac = None, -1.0, 0.0
        for cand in modes_k:
            m = mac(current.shape[sel], cand.shape[sel])
            df = abs(cand.frequency_hz - current.frequency_hz) / max(current.frequency_hz,
                                                                      1e-12)
            score = m / (1.0 + frequency_weight * df)
            if score > best_score:
                best, best_score, best_mac = cand, score, m
        if best is None:
            raise ValueError("a mode set in the sequence is empty")
        chosen.append(best)
        macs.append(best_mac)
        current = best
    return ModeTrack(indices=[m.index for m in chosen], modes=chosen,
                     frequencies_hz=np.array([m.frequency_hz for m in chosen]),
                     damping_ratios=np.array([m.damping_ratio for m in chosen]),
                     labels=[m.label for m in chosen], mac_to_previous=np.array(macs))
