"""chipmunk-js 6.1's broad and narrow phase, compiled, inside pymunk's Chipmunk 7 step.

chipmunk-js 6.1, the engine the human data were recorded in, and Chipmunk 7 share their solver
(sequential impulses with cached, bias and bounce terms) but not what they feed it: chipmunk-js
reports every penetrating vertex of a polygon pair (Chipmunk 7 at most two clipped points), gives
them all the pair's depth, applies each impulse at one point for both bodies, matches contacts from
step to step by its own vertex hashes, and visits the pairs in the order its bounding-box tree
reports them. ``OriginalContacts`` gives Chipmunk 7's solver exactly that, from C (``src/``):

* ``src/bbtree.c``: the original's tree, re-indexed over the shapes' boxes every step;
* ``src/collide.c``: its collision functions (circle-circle, circle-segment, circle-polygon,
  segment-polygon, polygon-polygon; chipmunk-js never collides two segments);
* ``src/engine.c``: the contact rewriting: a collision pre-solve points each arbiter at the
  original's contacts (or ignores it for the step, as it does a late contact at the start of a run:
  game.late_contacts), and a zero-strength constraint's hooks write the original's position bias and
  put the arbiters' solver data into the original's order and back.

Python builds the shapes' data once per level (``shapes.py``: a run copies them, the tool's are made
afresh); nothing in Python runs per step or per arbiter (but for a late contact that begins in a run
with goal contacts or collision noise). ``layout.py`` checks at import that pymunk's structs are the ones the C code was written
against. See docs/fidelity.md.
"""

from __future__ import annotations

from game.original_contacts import _native
from game.original_contacts.layout import ChipmunkLayoutError, check, function_addresses
from game.original_contacts.run import OriginalContacts

check(_native.layout())
_native.bind(*function_addresses())

__all__ = ["ChipmunkLayoutError", "OriginalContacts"]
