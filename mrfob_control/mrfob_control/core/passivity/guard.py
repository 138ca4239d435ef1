"""Runtime-guard entry point: accept or reject an MR-FOB parameter set in about a millisecond."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from mrfob_sim.core.validation import require_nonnegative

from .port import port_model
from .terminations import (
    Case,
    ControlOpen,
    FrictionFree,
    PDClosed,
    PORTS,
    Sampling,
    standard_cases,
    SystemParams,
)
from .verdicts import check_port, PortVerdict

__all__ = ['Report', 'check_mrfob_parameters', 'sampled_guard_cases']


@dataclass(frozen=True)
class Report:
    """Verdicts for a parameter set; ``passive`` is True iff every verdict is."""

    passive: bool
    reason: str  # first violated condition, or a summary when all are passive
    verdicts: tuple[PortVerdict, ...]

    def table(self) -> str:
        """Return a fixed-width table: port, terminations, verdict, min Re, w, margin."""
        head = ('port', 'terminations', 'sampling', 'verdict', 'min Re[Z]', 'unit', 'at w [rad/s]',
                'J_r margin')
        rows = [head]
        for v in self.verdicts:
            rows.append((v.port, v.terminations,
                         v.sampling.describe() if v.sampling else 'continuous',
                         'passive' if v.passive else ('NOT passive' if v.stable else 'UNSTABLE'),
                         f'{v.min_re:.4g}', v.unit, f'{v.w_min:.5g}',
                         v.margin.describe() if v.margin else '-'))
        widths = [max(len(r[i]) for r in rows) for i in range(len(head))]
        lines = ['  '.join(c.ljust(wd) for c, wd in zip(r, widths, strict=True)).rstrip()
                 for r in rows]
        lines.insert(1, '  '.join('-' * wd for wd in widths))
        return '\n'.join(lines)


def sampled_guard_cases() -> tuple[Case, ...]:
    """Return the cases a runtime guard checks at the controller's sample period.

    Only Lemma 1's environment-port case (control port open, no friction) discriminates
    between parameter sets once sampled: the PD-closed environment port and the control port
    fail by O(T^2) and O(T) for every J_r (docs/passivity.md), so checking them would only
    report "not passive" for every setting.
    """
    return (Case('environment', control=ControlOpen(), friction=FrictionFree()),)


def check_mrfob_parameters(J_m: float, k: float, J_r: float, f_r: float, omega_q: float, *,
                           f_m: float = 0.0, sample_period: float | None = None,
                           delay: bool = False, pd: PDClosed | None = None,
                           ports: Sequence[str] = ('environment', 'control'),
                           cases: Sequence[Case] | None = None,
                           margin: bool = False) -> Report:
    """Accept or reject an MR-FOB parameter set (runtime guard); fast (about 1 ms per port).

    Parameters
    ----------
    J_m : actuator inertia [kg m^2].  k : series stiffness [N m/rad].
    J_r : reference inertia [kg m^2].  f_r : reference viscous friction [N m s/rad].
    omega_q : Q(s) cut-off [rad/s] (not Hz).
    f_m : viscous friction assumed in the plant (Lemma 4) [N m s/rad]; 0 is the worst case.
    sample_period : controller period T [s]; None for the continuous-time verdict.
    delay : one sample of computation delay (sampled-data only).
    pd : PD gains used for terminations with the PD closed (default Table I).
    ports : ports whose standard cases are checked. The default leaves out the friction port:
        with any stiff termination it is not passive for any J_r (see docs/passivity.md), so it
        cannot discriminate between parameter sets.
    cases : explicit cases instead of :func:`standard_cases` filtered by ``ports``.
    margin : also compute the J_r margin of each case (slower: ~50 exact tests per case).

    Returns
    -------
    Report with ``passive``, ``reason`` (the violated condition) and one verdict per case.
    Invalid numbers raise ValueError naming the value and the rule.
    """
    params = SystemParams(J_m=J_m, k=k, J_r=J_r, f_r=f_r, omega_q=omega_q)
    require_nonnegative('f_m', f_m)
    for p in ports:
        if p not in PORTS:
            msg = f'port = {p!r} must be one of {PORTS}'
            raise ValueError(msg)
    sampling = None if sample_period is None else Sampling(sample_period, delay)
    if cases is None:
        cases = [c for c in standard_cases(f_m, pd) if c.port in ports]
        if f_m > 0.0:  # the guard uses the friction the user claims, not also the worst case
            cases = [c for c in cases if not (c.port in ('environment', 'control')
                                               and isinstance(c.friction, FrictionFree)
                                               and not isinstance(c.control, PDClosed))]
    verdicts = tuple(check_port(port_model(params, c, sampling), margin=margin) for c in cases)
    failed = [v for v in verdicts if not v.passive]
    if failed:
        v = failed[0]
        reason = f'{v.port} port [{v.terminations}]: {v.reason}'
    else:
        reason = f'all {len(verdicts)} port checks passive'
    return Report(not failed, reason, verdicts)
