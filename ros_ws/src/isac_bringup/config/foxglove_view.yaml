# Generated from the parameter specs in isac_common/params.py; the tests check it matches.
# Every value here is the default. Copy this file and pass it with --params-file to change one.
foxglove_view:
  ros__parameters:
    # TCP port of the Foxglove WebSocket server (always bound to 127.0.0.1); allowed [1, 65535]
    port: 8765
