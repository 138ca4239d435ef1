"""Runtime guard: accept or reject an MR-FOB parameter set in a few milliseconds.

:func:`check_mrfob_parameters` checks chosen ports and cases. :func:`guard` is the rule of the
controller's parameter guard, used by the node, ``analyze``, ``stack`` and the offline runner:
a sampled loop that is unstable at the controller's timing is refused
(:mod:`.stability`); the continuous-time check of the environment and control ports
(Lemmas 1, 3 and 4) decides passivity, and the sampled-data check at the controller period, of
:func:`sampled_guard_cases` only, can only warn.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from mrfob_control.core.validation import require_nonnegative

from .port import port_model
from .stability import loop_stability, LoopStability, LoopTiming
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

__all__ = ['GuardVerdict', 'Report', 'check_mrfob_parameters', 'guard', 'sampled_guard_cases']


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


@dataclass(frozen=True)
class GuardVerdict:
    """Verdict of :func:`guard`: ``stability`` refuses, ``continuous`` decides, the rest warns.

    An unstable sampled loop is refused whatever else holds (no override: it diverges). The
    paper's passivity guarantee is continuous-time, so a stable set whose sampled-data check
    fails at the controller period is accepted with :attr:`warning`, as is one whose loop is
    unstable only in one of the ``risks`` (more delay, ticks further apart).
    """

    continuous: Report  # environment and control ports, continuous time
    sampled: Report | None  # sampled_guard_cases() at sample_period; None without a period
    sample_period: float | None = None  # controller period T [s]
    stability: LoopStability | None = None  # the sampled loop; None without a period
    risks: tuple[tuple[str, LoopStability], ...] = ()  # (when, the loop then), see guard

    @property
    def stable(self) -> bool:
        """Whether the sampled loop is stable (True when no period was given to judge it)."""
        return self.stability is None or self.stability.stable

    @property
    def passive(self) -> bool:
        """Whether the set passes the passivity rule: the continuous-time verdict."""
        return self.continuous.passive

    @property
    def warning(self) -> str:
        """What an accepted set risks: sampled-data passivity lost, a loop unstable in a risk."""
        if not (self.passive and self.stable):
            return ''
        parts = []
        if self.sampled is not None and not self.sampled.passive:
            parts.append(f'passive in continuous time, but not at {1 / self.sample_period:g} Hz '
                         f'sampled-data: {self.sampled.reason}')
        parts += [f'stable at {self.stability.timing.describe()}, but not {when}: {loop.reason}'
                  for when, loop in self.risks if not loop.stable]
        return '; '.join(parts)

    @property
    def reason(self) -> str:
        """Why the set is rejected (instability first); for an accepted one the warning."""
        if not self.stable:
            return self.stability.reason
        return self.warning or self.continuous.reason


def guard(J_m: float, k: float, J_r: float, f_r: float, omega_q: float, *,
          sample_period: float | None = None, pd: PDClosed | None = None, f_m: float = 0.0,
          margin: bool = False, timing: LoopTiming | None = None,
          risks: Sequence[tuple[str, LoopTiming]] = ()) -> GuardVerdict:
    """Apply the runtime-guard rule to an MR-FOB parameter set (units as :class:`SystemParams`).

    Parameters
    ----------
    J_m, k : nominal actuator inertia [kg m^2] and series stiffness [N m/rad].
    J_r, f_r, omega_q : MR-FOB reference inertia [kg m^2], viscous friction [N m s/rad] and
        Q(s) cut-off [rad/s] (not Hz).
    sample_period : controller period T [s]; None skips the sampled-data checks (unless
        ``timing`` gives it).
    pd : PD gains of the PD-closed environment case and of the loop (default Table I).
    f_m : viscous friction the plant is known to have (Lemma 4) [N m s/rad]; 0, the worst
        case, is what the controller assumes.
    margin : also compute each case's J_r margin (slower).
    timing : the loop whose instability refuses the set (period, delay, observer torque,
        velocity source); default ``LoopTiming(sample_period)``, no delay.
    risks : (when, timing) of loops the set may also run in, e.g. ('with a one-tick delay',
        ...) or ticks further apart; a stable set unstable in one is accepted with a warning
        naming ``when`` (checked only when the set is stable; 0.3 ms per termination each).

    Returns
    -------
    GuardVerdict; invalid numbers raise ValueError naming the value and the rule.
    """
    if timing is not None:
        if sample_period is not None and sample_period != timing.period:
            msg = f'sample_period = {sample_period} s differs from timing.period = ' \
                  f'{timing.period} s'
            raise ValueError(msg)
        sample_period = timing.period
    continuous = check_mrfob_parameters(J_m, k, J_r, f_r, omega_q, pd=pd, f_m=f_m,
                                        margin=margin)
    sampled = stability = None
    found: tuple[tuple[str, LoopStability], ...] = ()
    if sample_period is not None:
        sampled = check_mrfob_parameters(J_m, k, J_r, f_r, omega_q, sample_period=sample_period,
                                         cases=sampled_guard_cases(), margin=margin)
        params = SystemParams(J_m=J_m, k=k, J_r=J_r, f_r=f_r, omega_q=omega_q)
        pd = PDClosed() if pd is None else pd
        stability = loop_stability(params, pd, timing or LoopTiming(sample_period), f_m=f_m)
        if stability.stable:
            found = tuple((when, loop_stability(params, pd, t, f_m=f_m)) for when, t in risks)
    return GuardVerdict(continuous, sampled, sample_period, stability, found)
