"""chipmunk-js 6.1's bounding-box tree broad phase, re-implemented to learn the original's pair order.

The solver's result depends on the order in which it visits contacts, and chipmunk-js visits them
in the order its broad phase reports shape pairs (and with the shapes of a pair in that order).
Chipmunk 7's tree is a descendant of the same code but fattens every leaf by its body's velocity,
so its tree, and its pair order, part from the original's after the first step. This module
replays the original's tree exactly (no fattening, leaves re-inserted whenever a shape's box leaves
its leaf, pair lists threaded through both leaves, time stamps) over the shapes' boxes of each step;
``game.narrow_phase`` uses the pairs it reports, in that order, as the original's arbiters.

Only what the game uses is here: insertion, the per-step re-index and query, and pair caching.
Objects are anything with ``bb_l, bb_b, bb_r, bb_t`` attributes (``game.narrow_phase.Geom``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

PairFunc = Callable[[Any, Any], None]


class Leaf:
    __slots__ = ("obj", "bb_l", "bb_b", "bb_r", "bb_t", "parent", "stamp", "pairs")
    is_leaf = True

    def __init__(self, obj: Any):
        self.obj = obj
        self.bb_l: float = obj.bb_l
        self.bb_b: float = obj.bb_b
        self.bb_r: float = obj.bb_r
        self.bb_t: float = obj.bb_t
        self.parent: Node | None = None
        self.stamp = 1
        self.pairs: Pair | None = None

    def contains_obj(self) -> bool:
        o = self.obj
        return bool(self.bb_l <= o.bb_l and self.bb_r >= o.bb_r and self.bb_b <= o.bb_b and self.bb_t >= o.bb_t)

    def mark_subtree(self, tree: BBTree, static_root: Leaf | Node | None, func: PairFunc | None) -> None:
        if self.stamp == tree.get_stamp():
            if static_root is not None:
                _mark_leaf_query(static_root, self, False, func)
            node: Leaf | Node = self
            while node.parent is not None:
                parent = node.parent
                if node is parent.A:
                    _mark_leaf_query(parent.B, self, True, func)
                else:
                    _mark_leaf_query(parent.A, self, False, func)
                node = parent
        else:
            pair = self.pairs
            while pair is not None:
                if self is pair.leaf_b:
                    if func is not None:
                        func(pair.leaf_a.obj, self.obj)
                    pair = pair.next_b
                else:
                    pair = pair.next_a

    def clear_pairs(self) -> None:
        pair = self.pairs
        self.pairs = None
        while pair is not None:
            if pair.leaf_a is self:
                nxt = pair.next_a
                _unlink(pair.prev_b, pair.leaf_b, pair.next_b)
            else:
                nxt = pair.next_b
                _unlink(pair.prev_a, pair.leaf_a, pair.next_a)
            pair = nxt

    def update(self, tree: BBTree) -> bool:
        """Re-insert the leaf if its object's box left it (the original has no velocity margin)."""
        if not self.contains_obj():
            o = self.obj
            self.bb_l, self.bb_b, self.bb_r, self.bb_t = o.bb_l, o.bb_b, o.bb_r, o.bb_t
            root = _subtree_remove(tree.root, self)
            tree.root = _subtree_insert(root, self)
            self.clear_pairs()
            self.stamp = tree.get_stamp()
            return True
        return False

    def add_pairs(self, tree: BBTree) -> None:
        dynamic = tree.dynamic_index
        if dynamic is not None:
            if dynamic.root is not None:
                _mark_leaf_query(dynamic.root, self, True, None)
        else:
            assert tree.static_index is not None
            self.mark_subtree(tree, tree.static_index.root, None)

class Node:
    __slots__ = ("bb_l", "bb_b", "bb_r", "bb_t", "parent", "A", "B")
    is_leaf = False

    def __init__(self, a: Leaf | Node, b: Leaf | Node):
        self.bb_l: float = min(a.bb_l, b.bb_l)
        self.bb_b: float = min(a.bb_b, b.bb_b)
        self.bb_r: float = max(a.bb_r, b.bb_r)
        self.bb_t: float = max(a.bb_t, b.bb_t)
        self.parent: Node | None = None
        self.A: Leaf | Node = a
        self.B: Leaf | Node = b
        a.parent = self
        b.parent = self

    def set_a(self, value: Leaf | Node) -> None:
        self.A = value
        value.parent = self

    def set_b(self, value: Leaf | Node) -> None:
        self.B = value
        value.parent = self

    def other_child(self, child: Leaf | Node) -> Leaf | Node:
        return self.B if self.A is child else self.A

    def replace_child(self, child: Leaf | Node, value: Leaf | Node) -> None:
        if self.A is child:
            self.set_a(value)
        else:
            self.set_b(value)
        node: Node | None = self
        while node is not None:
            a, b = node.A, node.B
            node.bb_l = min(a.bb_l, b.bb_l)
            node.bb_b = min(a.bb_b, b.bb_b)
            node.bb_r = max(a.bb_r, b.bb_r)
            node.bb_t = max(a.bb_t, b.bb_t)
            node = node.parent

    def mark_subtree(self, tree: BBTree, static_root: Leaf | Node | None, func: PairFunc | None) -> None:
        self.A.mark_subtree(tree, static_root, func)
        self.B.mark_subtree(tree, static_root, func)

class Pair:
    """A cached pair, threaded through both leaves' pair lists."""

    __slots__ = ("prev_a", "leaf_a", "next_a", "prev_b", "leaf_b", "next_b")

    def __init__(self, leaf_a: Leaf, next_a: Pair | None, leaf_b: Leaf, next_b: Pair | None):
        self.prev_a: Pair | None = None
        self.leaf_a, self.next_a = leaf_a, next_a
        self.prev_b: Pair | None = None
        self.leaf_b, self.next_b = leaf_b, next_b


def _mark_leaf_query(subtree: Leaf | Node, leaf: Leaf, left: bool, func: PairFunc | None) -> None:
    """The original's markLeafQuery: pair ``leaf`` with every leaf of ``subtree`` whose box it meets,
    depth first, A before B, as the original's recursion (a stack instead of calls)."""
    lo, b, r, t = leaf.bb_l, leaf.bb_b, leaf.bb_r, leaf.bb_t
    stack: list[Leaf | Node] = [subtree]
    while stack:
        n = stack.pop()
        if not (lo <= n.bb_r and n.bb_l <= r and b <= n.bb_t and n.bb_b <= t):
            continue
        if isinstance(n, Node):
            stack.append(n.B)
            stack.append(n.A)
        elif left:
            _pair_insert(leaf, n)
        else:
            if n.stamp < leaf.stamp:
                _pair_insert(n, leaf)
            if func is not None:
                func(leaf.obj, n.obj)


def _set_prev(pair: Pair, leaf: Leaf, prev: Pair | None) -> None:
    """Set ``pair``'s back link on ``leaf``'s thread (a pair is threaded through both its leaves)."""
    if pair.leaf_a is leaf:
        pair.prev_a = prev
    else:
        pair.prev_b = prev


def _unlink(prev: Pair | None, leaf: Leaf, nxt: Pair | None) -> None:
    if nxt is not None:
        _set_prev(nxt, leaf, prev)
    if prev is not None:
        if prev.leaf_a is leaf:
            prev.next_a = nxt
        else:
            prev.next_b = nxt
    else:
        leaf.pairs = nxt


def _pair_insert(a: Leaf, b: Leaf) -> None:
    next_a, next_b = a.pairs, b.pairs
    pair = Pair(a, next_a, b, next_b)
    a.pairs = b.pairs = pair
    if next_a is not None:
        _set_prev(next_a, a, pair)
    if next_b is not None:
        _set_prev(next_b, b, pair)


def _proximity(a: Leaf | Node, b: Leaf | Node) -> float:
    return abs(a.bb_l + a.bb_r - b.bb_l - b.bb_r) + abs(a.bb_b + a.bb_t - b.bb_b - b.bb_t)


def _subtree_insert(subtree: Leaf | Node | None, leaf: Leaf) -> Leaf | Node:
    """Insert ``leaf`` below ``subtree``, descending towards the cheaper child; returns the new
    subtree root. (The original recurses; this loop visits and grows the same nodes.)"""
    if subtree is None:
        return leaf  # (the leaf keeps whatever parent it had, as in the original)
    if isinstance(subtree, Leaf):
        return Node(leaf, subtree)
    lo, b, r, t = leaf.bb_l, leaf.bb_b, leaf.bb_r, leaf.bb_t
    node: Node = subtree
    while True:
        na, nb = node.A, node.B
        area_a = (na.bb_r - na.bb_l) * (na.bb_t - na.bb_b)
        area_b = (nb.bb_r - nb.bb_l) * (nb.bb_t - nb.bb_b)
        cost_a = area_b + (max(na.bb_r, r) - min(na.bb_l, lo)) * (max(na.bb_t, t) - min(na.bb_b, b))
        cost_b = area_a + (max(nb.bb_r, r) - min(nb.bb_l, lo)) * (max(nb.bb_t, t) - min(nb.bb_b, b))
        if cost_a == cost_b:
            cost_a = _proximity(na, leaf)
            cost_b = _proximity(nb, leaf)
        node.bb_l = min(node.bb_l, lo)
        node.bb_b = min(node.bb_b, b)
        node.bb_r = max(node.bb_r, r)
        node.bb_t = max(node.bb_t, t)
        child = nb if cost_b < cost_a else na
        if isinstance(child, Leaf):
            pair = Node(leaf, child)
            if child is nb:
                node.set_b(pair)
            else:
                node.set_a(pair)
            return subtree
        node = child


def _subtree_remove(subtree: Leaf | Node | None, leaf: Leaf) -> Leaf | Node | None:
    if leaf is subtree:
        return None
    parent = leaf.parent
    assert parent is not None and subtree is not None
    if parent is subtree:
        other = parent.other_child(leaf)
        other.parent = subtree.parent
        return other
    grand = parent.parent
    assert grand is not None
    grand.replace_child(parent, parent.other_child(leaf))
    return subtree


class BBTree:
    """One of the original's two trees: the static shapes', or the moving shapes' (which points at
    the static one and queries it)."""

    def __init__(self, static_index: BBTree | None = None):
        self.static_index = static_index
        self.dynamic_index: BBTree | None = None
        if static_index is not None:
            static_index.dynamic_index = self
        self.leaves: dict[int, Leaf] = {}
        self.order: list[Leaf] = []  # leaves by ascending hash id (a JavaScript object's key order)
        self.root: Leaf | Node | None = None
        self.stamp = 0

    def get_stamp(self) -> int:
        d = self.dynamic_index
        return d.stamp if d is not None and d.stamp else self.stamp

    def increment_stamp(self) -> None:
        d = self.dynamic_index
        if d is not None and d.stamp:
            d.stamp += 1
        else:
            self.stamp += 1

    def insert(self, obj: Any, hashid: int) -> None:
        leaf = Leaf(obj)
        self.leaves[hashid] = leaf
        self.order = [self.leaves[k] for k in sorted(self.leaves)]
        self.root = _subtree_insert(self.root, leaf)
        leaf.stamp = self.get_stamp()
        leaf.add_pairs(self)
        self.increment_stamp()

    def reindex_query(self, func: PairFunc) -> None:
        """Re-insert moved leaves, then report every overlapping pair (dynamic first when its
        leaf was re-inserted this step, else in the cached pair's order)."""
        if self.root is None:
            return
        for leaf in self.order:
            leaf.update(self)
        static_root = self.static_index.root if self.static_index is not None else None
        assert self.root is not None
        self.root.mark_subtree(self, static_root, func)
        self.increment_stamp()
