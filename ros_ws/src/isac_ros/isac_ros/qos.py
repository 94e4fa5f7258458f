"""QoS profiles of the topic contract, built from :data:`isac_common.topics.QOS_POLICIES` (the
one definition, which the bag metadata also reads), and the endpoints every node makes from it."""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from isac_common.topics import QOS_POLICIES


def _profile(policies: dict) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy[policies['history'].upper()],
        depth=policies['depth'],
        reliability=ReliabilityPolicy[policies['reliability'].upper()],
        durability=DurabilityPolicy[policies['durability'].upper()],
    )


PROFILES = {name: _profile(policies) for name, policies in QOS_POLICIES.items()}
SLOT_QOS = PROFILES['slot']
LATCHED_QOS = PROFILES['latched']
CLOCK_QOS = PROFILES['clock']


def qos_of(topic) -> QoSProfile:
    """The QoS profile of a topic of the contract (:mod:`isac_common.topics`)."""
    return PROFILES[topic.qos]


def publisher(node, topic):
    """A publisher of ``node`` on a topic of the contract, with the contract's type and QoS."""
    return node.create_publisher(topic.message_class(), topic.name, qos_of(topic))


def subscription(
    node, topic, callback, raw: bool = False, min_depth: int = 0, keep_all: bool = False, event_callbacks=None
):
    """A subscription of ``node`` to a topic of the contract (``raw``: serialized CDR bytes).

    ``min_depth`` deepens the reader's own history and ``keep_all`` keeps every sample until taken
    (a reader's history is not matched against the writer's): a recorder must keep every message
    that arrives while it is busy, and a node's clock reader every tick, where a node wants only
    the newest input."""
    qos = qos_of(topic)
    if qos.depth < min_depth:
        qos = QoSProfile(history=qos.history, depth=min_depth, reliability=qos.reliability, durability=qos.durability)
    if keep_all:
        qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=qos.reliability, durability=qos.durability)
    return node.create_subscription(
        topic.message_class(), topic.name, callback, qos, raw=raw, event_callbacks=event_callbacks
    )
