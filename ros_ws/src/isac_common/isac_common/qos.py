"""QoS profiles of the topic contract, shared by every node, the recorder and the replayer."""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Per-slot data: reliable, with room for a burst of slots (lockstep runs as fast as it can), and
# transient local: a subscription that matches a publisher a moment late (discovery at start-up is
# not simultaneous) still gets the slots it missed. Losing one would stall the lockstep loop until
# the simulator's timeout; the slot inboxes drop any repeat.
SLOT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Published once and needed by late joiners: Eve's known path.
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
# The simulator's clock: reliable and transient local with depth 1, so that a node that (re)starts
# learns the current slot at once, and never an old one from a history of clocks first.
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
