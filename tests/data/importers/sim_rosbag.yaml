# rosbag fixture (make_fixtures.py) -> tracks/1, as the simulated demonstration it was written from
format: mapping/1
demo_id: sim-rosbag
task: ikea_lack
fps: 30
agents:
  h1: {role: main}
  h2: {role: assistant}
hands:
  h1.left: {agent: h1, side: left, source: /h1/left}
  h1.right: {agent: h1, side: right, source: /h1/right}
  h2.left: {agent: h2, side: left, source: /h2/left}
  h2.right: {agent: h2, side: right, source: /h2/right}
objects:
  table_leg1: {type: table_leg, role: part, shape: segment, source: table_leg1, axis: x, length: 0.4}
  table_leg2: {type: table_leg, role: part, shape: segment, source: table_leg2, axis: x, length: 0.4}
  table_top: {type: table_top, role: base, shape: rectangle, source: table_top, axis: x, size: [0.55, 0.55]}
  platform: {type: platform, role: support, shape: rectangle, positions: [[-0.8, -0.5, 0], [0.8, -0.5, 0], [0.8, 0.5, 0], [-0.8, 0.5, 0]]}
