# A mission with a mistake, for `gozone check examples/bad.yaml` (README): the cycle's second
# leg goes to a zone x that the file never defines. Every other example is a valid mission.
gozone: 1
name: bad
zones: {a: [0, 0], b: [50, 0], c: [50, 40]}
cycles:
  tri:
    - {from: a, to: b, heading: 90, until: {elapsed: 50}}
    - {from: b, to: x, heading: 0, until: {elapsed: 40}}
    - {from: c, to: a, heading: 231, until: {elapsed: 64}}
