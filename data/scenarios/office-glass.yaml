# The office with glass: panes beside the route on its first two legs and one across the inner
# room's doorway, so the camera sees through them to what lies behind while the laser stops at
# them (docs/scenarios.md, Glass). Teach and repeat at noon with the realistic camera, the sun
# falling through the skylights and glinting on the panes.
extends: office
name: office-glass
camera: {model: realistic}
daylight: {hour: 12}
walls:
  - {a: [5.5, -0.8], b: [9.0, -0.8], thickness: 0.02, height: 2.2, style: glass}
  - {a: [5.0, 1.5], b: [6.0, 1.5], thickness: 0.02, height: 2.2, style: glass}
  - {a: [11.8, 3.0], b: [11.8, 7.0], thickness: 0.02, height: 2.2, style: glass}
