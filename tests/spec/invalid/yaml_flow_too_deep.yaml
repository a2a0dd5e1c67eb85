scenario:
  name: case
  duration: 5.0
contacts:
  left_foot: {body: l_foot}
  right_foot: {body: r_foot}
tasks:
  balance:
    kind: com
    axes: xy
  reach:
    kind: frame
    frame: l_hand
    position: {target: [[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]], duration: 1.0}
    level: 1
