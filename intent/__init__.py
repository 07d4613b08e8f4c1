"""intent: the pure-numpy intent model.

Primitives, bases, LWPR, model queue, belief, selector, engine, metrics. No I/O, no clock.
"""
