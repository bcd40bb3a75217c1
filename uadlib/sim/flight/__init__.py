"""Paper 000's closed-loop avoidance flight through the obstacle world (see docs/flight.md).

``course`` (the obstacle courses and their preset paths), ``perception`` (the depth and detector
stand-ins and the image-based perception), ``loop`` (the flight: render, perceive, decide, move),
``plots`` (the top view) and ``run`` (:func:`~uadlib.sim.flight.run.fly_course`, the flight of
``uad-avoid --sim`` as one call: a run folder with the records, overlays and the top view).
"""
