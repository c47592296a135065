# The KTH human-human handovers (Khanna, Bjorkman, Smith, RO-MAN 2023) as tracks/1:
#   taskkb convert --from optitrack DIR --map ingest/parser/importers/maps/kth_handover.yaml -o kth.tracks.json
# Motive rigid bodies at 120 Hz, metres, quaternions x, y, z, w. Each hand is one point, the hand
# segment's origin (used as the wrist). The baton is a 0.45 m segment along its local x axis,
# centred on its pose; the table it rests on is a support plane 1.5 cm under the baton's lowest point at rest.
format: mapping/1
demo_id: kth-handover-sample
task: handover
fps: 120
length_unit: m
quaternion: xyzw
agents:
  taker: {role: main}
  giver: {role: assistant}
hands:
  giver.left: {agent: giver, side: left, source: giver_LHand}
  giver.right: {agent: giver, side: right, source: giver_RHand}
  taker.left: {agent: taker, side: left, source: taker_LHand}
  taker.right: {agent: taker, side: right, source: taker_RHand}
objects:
  baton: {type: baton, role: part, shape: segment, source: baton, axis: x, length: 0.45}
  table: {type: table, role: support, shape: rectangle, below: baton, margin: 0.015, extent: 3.0}
