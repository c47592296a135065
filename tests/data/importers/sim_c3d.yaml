# c3d fixture (make_fixtures.py) -> tracks/1, as the simulated demonstration it was written from
format: mapping/1
demo_id: sim-c3d
task: ikea_lack
length_unit: mm
agents:
  h1: {role: main}
  h2: {role: assistant}
hands:
  h1.left:
    agent: h1
    side: left
    keypoints: {wrist: h1.left.wrist, thumb_tip: h1.left.thumb_tip, index_tip: h1.left.index_tip, middle_tip: h1.left.middle_tip, pinky_tip: h1.left.pinky_tip}
  h1.right:
    agent: h1
    side: right
    keypoints: {wrist: h1.right.wrist, thumb_tip: h1.right.thumb_tip, index_tip: h1.right.index_tip, middle_tip: h1.right.middle_tip, pinky_tip: h1.right.pinky_tip}
  h2.left:
    agent: h2
    side: left
    keypoints: {wrist: h2.left.wrist, thumb_tip: h2.left.thumb_tip, index_tip: h2.left.index_tip, middle_tip: h2.left.middle_tip, pinky_tip: h2.left.pinky_tip}
  h2.right:
    agent: h2
    side: right
    keypoints: {wrist: h2.right.wrist, thumb_tip: h2.right.thumb_tip, index_tip: h2.right.index_tip, middle_tip: h2.right.middle_tip, pinky_tip: h2.right.pinky_tip}
objects:
  table_leg1: {type: table_leg, role: part, shape: segment, markers: [table_leg1.0, table_leg1.1]}
  table_leg2: {type: table_leg, role: part, shape: segment, markers: [table_leg2.0, table_leg2.1]}
  table_top: {type: table_top, role: base, shape: rectangle, markers: [table_top.0, table_top.1, table_top.2, table_top.3]}
  platform: {type: platform, role: support, shape: rectangle, positions: [[-800, -500, 0], [800, -500, 0], [800, 500, 0], [-800, 500, 0]]}
