# A mission that proves SAFE under the default safety.errors (docs/nets.md, "What a safe
# mission needs"), on a synthetic western shore (examples/make_shoal.py).
#
# One cycle across the shore, between two drop-offs: East until deeper than 3.3 m (off the
# terrace into the basin), North 40 s, West until shallower than 2 m (off the terrace onto
# the shoal, the shelf along the shore), South 40 s. The legs that end on an isobath run
# across the shore and forget the east-west error of the legs before them, lap after lap;
# beyond the West leg's isobath the shoal stays deeper than min_depth + the depth error for
# some 90 m, more than the fastest vehicle can overrun before the slowest has met the
# isobath (and a vehicle whose sounder lies stops on the capped timeout, before the shore).
# Along the shore the set of possible positions widens lap after lap: the shore is straight
# and surveyed 200 m either way for it.
gozone: 1
name: shoal
speed: 0.8                      # m/s, the Folaga at cruise thrust
start: a
origin: {lat: 48.3520, lon: -4.5500}
detection: {hysteresis: 0.10, confirm: 3}
timeout_factor: 3.0
bathymetry: shoal_bathy.xyz     # a synthetic survey: examples/make_shoal.py
safety:
  sensor_timeout: 5.0
  min_depth: 0.5
  errors:                       # the defaults, stated: what the proof in the world assumes
    heading: 3.0                # deg
    speed: 0.1                  # fraction of speed, either way
    current: 0.05               # m/s, any direction
    depth: 0.1                  # m, echosounder and survey
    start: 5.0                  # m around the start zone
zones:
  a: [0, 0]                     # on the 2 m isobath, the shoal's edge
  b: [50, 0]                    # on the 3.3 m isobath, the terrace's edge
  c: [50, 32]
  d: [0, 32]
cycles:
  shore:
    - {from: a, to: b, heading: 90,  until: {crosses: 3.3, going: deeper}}
    - {from: b, to: c, heading: 0,   until: {elapsed: 40}}
    - {from: c, to: d, heading: 270, until: {crosses: 2.0, going: shallower}}
    - {from: d, to: a, heading: 180, until: {elapsed: 40}}
