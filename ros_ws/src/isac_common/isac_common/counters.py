"""The names of the counters each node reports on /diagnostics: the one place they are defined.

Each node counts under these names (every one starts at 0 in its status), and the run summary
reports exactly these as its ``late_or_dropped`` figures: a counter added to a node is reported
without a second list to keep in step. Each is a running count since the node started; what it
counts is said where the node counts it."""

from __future__ import annotations

# Every onboard node's input inbox (isac_common.slots, isac_ros.slot_node): inputs refused by slot.
SLOT_INBOX = ('stale_input', 'future_input', 'conflicting_input', 'inbox_overflow', 'malformed_input', 'stale_clock')
# And what the inbox reports besides: clock claims no input witnessed, and the slots a restarted
# node re-ran from its inputs' history (catch_up_slots; its replayed inputs, catch_up_input, are
# expected and not reported as a loss).
SLOT_INBOX_FIGURES = ('clock_unwitnessed', 'catch_up_slots')

SENSING = (
    'malformed_cloud',
    'bad_delay',
    'no_bob_echo',
    'prediction_stale',
    'no_doppler_field',
    # radar_model: waveform: frames refused by reason (ofdm_radar.FrameRead), and detections beyond
    # radar_max_detections left out (the weakest).
    'frame_malformed',
    'frame_wrong_layout',
    'frame_not_finite',
    'detections_cut',
)
TRACKER = (
    'range_not_usable',
    'pose_not_finite',
    'feedback_invalid',
    'range_without_pose',
    'output_not_finite',
    'no_track_yet',
    'no_detection',
    'echo_malformed',
    'doppler_not_usable',
    'others_malformed',
    'eve_track_dropped',
)
PLANNER = (
    'prediction_not_finite',
    'prediction_missing',
    'prediction_stale',
    'prediction_outside_area',
    'eve_path_missing',
    'eve_path_stale',
    'eve_path_invalid',
    'eve_path_conflict',
    'pose_not_finite',
    'pose_jump',
    'predicted_state_invalid',
    'predicted_state_missing',
    'solver_flagged',
    'eve_track_unusable',
    # planner.sensing: eve | both: Eve clouds refused (layout or content), and slots that wanted one
    # to search for her and had none (planned as the paper's).
    'eve_cloud_invalid',
    'eve_cloud_missing',
    # jammer.enabled: link/jammer messages refused (layout, or content), and slots planned alone
    # because the jammer's shared state was older than jammer.link_max_age_slots (or refused).
    'link_malformed',
    'link_invalid',
    'jammer_link_stale',
)
# The jammer vehicle's jammer_node: link/plan messages refused, slots flown without a fresh shared
# plan (silent, towards Eve's last estimate), and slots where it replanned its own blocks (no
# proposal it could fly: not a loss, but the link's doing, so counted).
JAMMER = ('link_malformed', 'link_invalid', 'pose_not_finite', 'link_stale', 'jammer_replanned')
# sim_node's pacing and what it refused (its slots_flown is a count of work done, not of a loss).
SIM = (
    'lockstep_timeouts',
    'late_slots',
    'degraded_slots',
    'malformed_diagnostics',
    'malformed_waypoints',
    'implausible_statuses',
    'conflicting_waypoints',
    'stall_declarations',
    'malformed_jammer_commands',
    'invalid_jammer_commands',
    'conflicting_jammer_commands',
)

# What the run summary reports, from any node's status.
REPORTED = frozenset(SLOT_INBOX + SLOT_INBOX_FIGURES + SENSING + TRACKER + PLANNER + JAMMER + SIM)
