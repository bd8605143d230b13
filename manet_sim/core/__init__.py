"""The pure core: trajectories, motion, messages, random streams.

Nothing here imports simpy, yaml or matplotlib, prints, or keeps a clock: the
world calls it with plain values and it returns plain values.
"""
