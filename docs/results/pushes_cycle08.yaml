# The default robot at a 0.8 s step cycle: the friction-limited swing then has yaw reserve
# (the default 0.567 s cycle sits on the slip limit). Used by `antislip pushes`.
gait:
  cycle: 0.8
