# Eve walks south across Bob's road and meets it where Bob is about t = 19.5 s (slot 195): the UAV
# must pass her to stay with Bob (issue 14's planner study). Fields left out take the paper defaults.
name: eve-crossing
eve_start_xy: [600.0, 700.0]
eve_velocity_mps: [0.0, -8.0]
