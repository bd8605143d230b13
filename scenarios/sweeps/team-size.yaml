# Team size from 4 to 256 robots in the crossing-column layout of
# scenarios/team-size-base.yaml, collision-only against adaptive.
# Run: manet-sim sweep scenarios/sweeps/team-size.yaml --plot
base: ../team-size-base.yaml
seeds: 1
grid:
  robots.count: [4, 8, 16, 32, 64, 128, 256]
  algorithm: [collision-only, adaptive]
