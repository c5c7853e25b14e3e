# Environment D (ours): a detour. Each goal sits in the start's row behind a hole, so the straight way
# (4 moves) ends in the hole and the shortest safe path steps out of the row and back: 6 moves, over the
# top or the bottom, on either side.
# S start, G goal (+1, ends), H hole (-1, ends), . free (-0.5 a move). Actions: up, right, down, left.
name: env_d
grid: |
  .........
  GH..S..HG
  .........
