"""sros2-policy: the SROS2 access-control policy of the graph, made from the topic contract.

    sros2-policy [--namespace uav1] [--jammer-namespace uav2] [--out policy.xml]

One ``<enclave>`` per node (the simulator, the three onboard nodes, the recorder and run's
lifecycle driver; with ``--jammer-namespace``, a jammer run's, the jammer vehicle's jammer_node
too), each allowing exactly the topics the node publishes and subscribes to (from
:mod:`isac_common.topics`: which vehicle may publish what on the link) and the endpoints every
rclpy node makes of its own (``/rosout``,
``/parameter_events``, its parameter services; a managed node's lifecycle services and
transition events). Names follow the policy format: relative to the profile's ``ns``, absolute
with a leading '/', private with '~'. On a ROS install (DDS Security is not in the PyPI Fast DDS
build) ``ros2 security generate_artifacts -k KEYSTORE -p policy.xml`` turns it into the keystore;
see docs/fleet.md.
"""

from __future__ import annotations

import argparse
import sys
from xml.sax.saxutils import escape

from isac_common import topics

POLICY_VERSION = '0.2.0'
RECORDER = 'recorder'
DRIVER = 'lifecycle_driver'

# What rclpy makes for every node besides what the node itself asks for.
BASE_PUBLISHED = ('/rosout', '/parameter_events')
TYPE_DESCRIPTION_SERVICE = ('~/get_type_description',)  # every node, since Jazzy
PARAMETER_SERVICES = TYPE_DESCRIPTION_SERVICE + (
    '~/describe_parameters',
    '~/get_parameter_types',
    '~/get_parameters',
    '~/list_parameters',
    '~/set_parameters',
    '~/set_parameters_atomically',
)
# ... and for a managed node (rclpy.lifecycle).
LIFECYCLE_SERVICES = (
    '~/change_state',
    '~/get_available_states',
    '~/get_available_transitions',
    '~/get_state',
    '~/get_transition_graph',
)
LIFECYCLE_PUBLISHED = ('~/transition_event',)
DRIVER_CALLS = ('change_state', 'get_state')  # what isac_bringup.lifecycle calls


def endpoints(node: str, namespace: str = '/', jammer_namespace: str | None = None) -> dict[str, list[str]]:
    """The policy names a node publishes, subscribes, replies (services) and requests (clients).
    Under a namespace the clock is the namespace's (run --namespace remaps /clock there). With
    ``jammer_namespace`` (a jammer run; ``namespace`` the ISAC vehicle's), each node names the
    other vehicle's topics absolutely, and jammer_node lives in ``jammer_namespace``."""
    jammer = jammer_namespace is not None
    ns = topics.normalise_namespace(namespace)
    jammer_ns = topics.normalise_namespace(jammer_namespace) if jammer else None
    own_vehicle = topics.JAMMER_VEHICLE if node == topics.JAMMER else topics.ISAC_VEHICLE

    def name(topic: topics.Topic) -> str:
        if topic is topics.CLOCK and ns != '/':
            # The one world's clock, in the ISAC vehicle's namespace (run remaps jammer_node's there too).
            return topic.name.lstrip('/') if own_vehicle == topics.ISAC_VEHICLE else f'{ns.rstrip("/")}{topic.name}'
        if topic.vehicle != own_vehicle and not topic.is_global:
            assert jammer_ns is not None
            return topic.resolved(jammer_ns if topic.vehicle == topics.JAMMER_VEHICLE else ns)
        return topic.name

    if node == RECORDER:
        # It reads every topic, and says on /diagnostics what its bag lacks (isac_bringup.record).
        recorded = topics.CONTRACT + (topics.JAMMER_CONTRACT if jammer else ())
        published, subscribed = [name(topics.DIAGNOSTICS)], [name(t) for t in recorded]
    elif node == DRIVER:
        published, subscribed = [], []
    else:
        pub, sub = topics.endpoints(node, jammer)
        published, subscribed = [name(t) for t in pub], [name(t) for t in sub]
    managed = node in topics.ONBOARD or node == topics.JAMMER
    # run's driver has no parameter services of its own; it calls the onboard nodes' lifecycle
    # services (by relative name: it lives in the graph's namespace), and jammer_node's by its
    # absolute name.
    replied = (
        TYPE_DESCRIPTION_SERVICE if node == DRIVER else PARAMETER_SERVICES + (LIFECYCLE_SERVICES if managed else ())
    )
    driven = list(topics.ONBOARD) + ([f'{jammer_ns.rstrip("/")}/{topics.JAMMER}'] if jammer_ns is not None else [])
    requested = [f'{n}/{s}' for n in driven for s in DRIVER_CALLS] if node == DRIVER else []
    return {
        'publish': sorted(published + list(BASE_PUBLISHED) + (list(LIFECYCLE_PUBLISHED) if managed else [])),
        'subscribe': sorted(subscribed),
        'reply': sorted(replied),
        'request': sorted(requested),
    }


def resolve(name: str, namespace: str, node: str) -> str:
    """A policy name as SROS2 expands it for the node ``namespace``/``node``."""
    if name.startswith('/'):
        return name
    ns = topics.normalise_namespace(namespace).rstrip('/')
    if name.startswith('~'):
        return f'{ns}/{node}{name[1:]}'
    return f'{ns}/{name}'


NODES = topics.NODES + (RECORDER, DRIVER)


def policy_xml(namespace: str = '/', jammer_namespace: str | None = None) -> str:
    """The policy of a graph in ``namespace``; with ``jammer_namespace``, of a jammer run: both
    vehicles' nodes, the jammer's in its namespace (its own enclave, for its own keys)."""
    ns = topics.normalise_namespace(namespace)
    jammer_ns = topics.normalise_namespace(jammer_namespace) if jammer_namespace is not None else None
    if jammer_ns is not None and (ns == '/' or jammer_ns in ('/', ns)):
        raise ValueError(
            f'a jammer run needs two distinct vehicle namespaces, neither the root: got {ns!r} and {jammer_ns!r}'
        )
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<!-- Generated from the topic contract (isac_common/topics.py) by sros2-policy'
        + (f' for namespace {ns}' if ns != '/' else '')
        + (f' and the jammer vehicle in {jammer_ns}' if jammer_ns is not None else '')
        + '; a test checks it against the running graph. -->',
        f'<policy version="{POLICY_VERSION}">',
        '  <enclaves>',
    ]
    for node in NODES + ((topics.JAMMER,) if jammer_ns is not None else ()):
        eps = endpoints(node, ns, jammer_ns)
        node_ns = jammer_ns if node == topics.JAMMER else ns
        assert node_ns is not None
        out += [
            f'    <enclave path="{escape(node_ns.rstrip("/"))}/{node}">',
            '      <profiles>',
            f'        <profile ns="{escape(node_ns)}" node="{node}">',
        ]
        for kind, attr in (('publish', 'topics publish'), ('subscribe', 'topics subscribe')):
            if eps[kind]:
                out.append(f'          <{attr}="ALLOW">')
                out += [f'            <topic>{escape(name)}</topic>' for name in eps[kind]]
                out.append('          </topics>')
        for kind in ('reply', 'request'):
            if eps[kind]:
                out.append(f'          <services {kind}="ALLOW">')
                out += [f'            <service>{escape(name)}</service>' for name in eps[kind]]
                out.append('          </services>')
        out += ['        </profile>', '      </profiles>', '    </enclave>']
    out += ['  </enclaves>', '</policy>', '']
    return '\n'.join(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog='sros2-policy', description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument('--namespace', default='/', help='the namespace the graph runs in (run --namespace)')
    parser.add_argument(
        '--jammer-namespace',
        default=None,
        metavar='NS',
        help="a jammer run's (jammer.enabled): the jammer vehicle's namespace (jammer.namespace, uav2); "
        "--namespace is then the ISAC vehicle's (jammer.isac_namespace, uav1)",
    )
    parser.add_argument('--out', default=None, help='write the policy here (default: standard output)')
    args = parser.parse_args(argv)
    try:
        text = policy_xml(args.namespace, args.jammer_namespace)
    except ValueError as exc:
        print(f'error: --namespace {args.namespace} --jammer-namespace {args.jammer_namespace}: {exc}', file=sys.stderr)
        return 2
    if args.out:
        with open(args.out, 'w') as f:
            f.write(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
