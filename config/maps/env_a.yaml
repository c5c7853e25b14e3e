# Environment A (paper, Fig. 1): small. Two goals reached by equally short paths (4 moves), one going
# left and one going right from the start, with holes between them.
# S start, G goal (+1, ends), H hole (-1, ends), . free (-0.5 a move). Actions: up, right, down, left.
name: env_a
grid: |
  ..S..
  .HHH.
  G.H.G
