scenario:
  name: case
  duration: 5.0
contacts:
  left_foot: {body: l_foot}
  right_foot: {body: r_foot}
# six levels of nine aliases: 9^6 values once expanded
x-anchors:
  lol0: &lol0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]
  lol1: &lol1 [*lol0, *lol0, *lol0, *lol0, *lol0, *lol0, *lol0, *lol0, *lol0]
  lol2: &lol2 [*lol1, *lol1, *lol1, *lol1, *lol1, *lol1, *lol1, *lol1, *lol1]
  lol3: &lol3 [*lol2, *lol2, *lol2, *lol2, *lol2, *lol2, *lol2, *lol2, *lol2]
  lol4: &lol4 [*lol3, *lol3, *lol3, *lol3, *lol3, *lol3, *lol3, *lol3, *lol3]
  lol5: &lol5 [*lol4, *lol4, *lol4, *lol4, *lol4, *lol4, *lol4, *lol4, *lol4]
tasks:
  balance:
    kind: com
    axes: xy
  reach:
    kind: frame
    frame: l_hand
    position: {target: [0.3, 0.1, 0.8], duration: 1.0}
    level: 1
