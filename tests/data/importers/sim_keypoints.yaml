# keypoints fixture (make_fixtures.py) -> tracks/1, as the simulated demonstration it was written from
format: mapping/1
demo_id: sim-keypoints
task: ikea_lack
agents:
  h1: {role: main}
  h2: {role: assistant}
hands:
  h1.left:
    agent: h1
    side: left
    keypoints: {wrist: p0.left.wrist, thumb_tip: p0.left.thumb_tip, index_tip: p0.left.index_finger_tip, middle_tip: p0.left.middle_finger_tip, pinky_tip: p0.left.pinky_tip}
  h1.right:
    agent: h1
    side: right
    keypoints: {wrist: p0.right.wrist, thumb_tip: p0.right.thumb_tip, index_tip: p0.right.index_finger_tip, middle_tip: p0.right.middle_finger_tip, pinky_tip: p0.right.pinky_tip}
  h2.left:
    agent: h2
    side: left
    keypoints: {wrist: p1.left.wrist, thumb_tip: p1.left.thumb_tip, index_tip: p1.left.index_finger_tip, middle_tip: p1.left.middle_finger_tip, pinky_tip: p1.left.pinky_tip}
  h2.right:
    agent: h2
    side: right
    keypoints: {wrist: p1.right.wrist, thumb_tip: p1.right.thumb_tip, index_tip: p1.right.index_finger_tip, middle_tip: p1.right.middle_finger_tip, pinky_tip: p1.right.pinky_tip}
objects:
  table_leg1: {type: table_leg, role: part, shape: segment, source: table_leg1, axis: x, length: 0.4}
  table_leg2: {type: table_leg, role: part, shape: segment, source: table_leg2, axis: x, length: 0.4}
  table_top: {type: table_top, role: base, shape: rectangle, source: table_top, axis: x, size: [0.55, 0.55]}
  platform: {type: platform, role: support, shape: rectangle, positions: [[-0.8, -0.5, 0], [0.8, -0.5, 0], [0.8, 0.5, 0], [-0.8, 0.5, 0]]}
