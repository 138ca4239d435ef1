"""The ``--qos-*`` options of ``topic echo`` and ``topic pub``, and echo's choice of a profile."""

from __future__ import annotations

import argparse

from ros2_pip.options import Arg, arg

__all__ = ['profile_from_args', 'qos_args', 'subscription_profile']

OVERRIDES = ('qos_depth', 'qos_history', 'qos_reliability', 'qos_durability',
             'qos_liveliness', 'qos_liveliness_lease_duration_seconds')


def qos_args(role: str, default: str) -> tuple[Arg, ...]:
    """Return the QoS options of a verb that subscribes or publishes (``role``)."""
    from rclpy import qos

    def policy(name: str, keys, what: str) -> Arg:
        return arg(f'--qos-{name}', choices=keys, default=None,
                   help=f"{what} to {role} with, instead of the profile's")

    return (
        arg('--qos-profile', choices=qos.QoSPresetProfiles.short_keys(), default=default,
            help=f'the QoS profile to {role} with (default: {default})'),
        arg('--qos-depth', metavar='N', type=int, default=None,
            help=f"queue depth to {role} with, instead of the profile's"),
        policy('history', qos.QoSHistoryPolicy.short_keys(), 'history policy'),
        policy('reliability', qos.QoSReliabilityPolicy.short_keys(), 'reliability'),
        policy('durability', qos.QoSDurabilityPolicy.short_keys(), 'durability'),
        policy('liveliness', qos.QoSLivelinessPolicy.short_keys(), 'liveliness'),
        arg('--qos-liveliness-lease-duration-seconds', metavar='S', type=float, default=None,
            help=f"liveliness lease duration [s] to {role} with, instead of the profile's"),
    )


def overridden(args: argparse.Namespace) -> bool:
    """Whether any single policy was given on the command line."""
    return any(getattr(args, name) is not None for name in OVERRIDES)


def profile_from_args(args: argparse.Namespace):
    """``--qos-profile`` with the policies given on the command line put in."""
    from rclpy import qos
    from rclpy.duration import Duration

    profile = qos.QoSPresetProfiles.get_from_short_key(args.qos_profile)
    for option, policy, field in (
            (args.qos_history, qos.QoSHistoryPolicy, 'history'),
            (args.qos_reliability, qos.QoSReliabilityPolicy, 'reliability'),
            (args.qos_durability, qos.QoSDurabilityPolicy, 'durability'),
            (args.qos_liveliness, qos.QoSLivelinessPolicy, 'liveliness')):
        if option:
            setattr(profile, field, policy.get_from_short_key(option))
    lease = args.qos_liveliness_lease_duration_seconds
    if lease is not None and lease >= 0:
        profile.liveliness_lease_duration = Duration(seconds=lease)
    if args.qos_depth is not None and args.qos_depth >= 0:
        profile.depth = args.qos_depth
    elif profile.durability == qos.QoSDurabilityPolicy.TRANSIENT_LOCAL and profile.depth == 0:
        profile.depth = 1  # a latched sample needs room for one
    return profile


def subscription_profile(args: argparse.Namespace, publishers: list):
    """Choose echo's profile: the options', if a policy is given, else one all publishers match.

    ``--qos-profile`` (sensor_data: best effort, volatile) turns reliable only when every
    publisher is reliable, and transient local only when every one is; with publishers that
    disagree the weaker policy reaches them all, and a line says so.
    """
    from rclpy.qos import DurabilityPolicy, QoSPresetProfiles, ReliabilityPolicy

    if overridden(args):
        return profile_from_args(args)
    profile = QoSPresetProfiles.get_from_short_key(args.qos_profile)
    if not publishers:
        return profile
    for field, strong, weak in (('reliability', ReliabilityPolicy.RELIABLE,
                                 ReliabilityPolicy.BEST_EFFORT),
                                ('durability', DurabilityPolicy.TRANSIENT_LOCAL,
                                 DurabilityPolicy.VOLATILE)):
        offering = sum(getattr(p.qos_profile, field) == strong for p in publishers)
        if offering == len(publishers):
            setattr(profile, field, strong)
        else:
            if offering:
                kind = f'QoS{field.title()}Policy'
                print(f'Some, but not all, publishers are offering {kind}.{strong.name}. '
                      f'Falling back to {kind}.{weak.name} as it will connect to all '
                      'publishers')
            setattr(profile, field, weak)
    return profile
