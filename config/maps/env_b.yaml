# Environment B (paper, Fig. 1): larger, with several optimal paths (6 moves) to the goal on each side.
# The left/right choice is made in the first two rows, which is where biased teachers' preference applies
# (`rows: [0, 1]`); below, holes split the ways to each goal.
# S start, G goal (+1, ends), H hole (-1, ends), . free (-0.5 a move). Actions: up, right, down, left.
name: env_b
grid: |
  ....S....
  .........
  ..H...H..
  .G.....G.
  ..H.H.H..
