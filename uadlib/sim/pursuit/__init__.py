"""Paper 001's closed pursuit loop: a visual servo flies the follower of the drone-pursuit world
(:mod:`uadlib.worlds.pursuit`) from a detector's boxes (``loop``; see docs/tracking.md)."""
