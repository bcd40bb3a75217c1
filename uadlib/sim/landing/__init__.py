"""The closed-loop landing of :mod:`uadlib.landing` on a moving platform (see docs/landing.md):
``world`` (the platform, its detector and the range finder) and ``loop`` (the quad-rotor in wind
flown by the landing controller, and the scenario metrics)."""
