"""The moves of the local search (`service.solvers.local_search`) and which of them improve.

`improving_moves(search, u)` evaluates, for point u and each of its nearest points v,
every move that puts u next to v: u alone in a new trip, relocate u before or after v,
swap u and v, 2-opt when v is in u's trip, and the four 2-opt* exchanges that create
the arc (u, v) when it is not. It reads the search's state (trips, each point's trip
and place, the arcs into and out of each point, its partial lengths along its trip) and
costs O(1) a move. A move that lengthens a trip is kept only within `search.grow_limit_m`.

Trip lengths are d'-lengths (flight plus task hovers as distance, see
`service.solvers.local_search`), arcs real metres: a change in total length is the same
in both (every point's hover stays in the plan), and only a trip that gains or loses a
point gains or loses its hover (`search.hover_m`): a relocation or swap adds the hovers
it moves, a 2-opt* those its partial lengths miscount (`_two_opt_star_hover_shift_m`).
These corrections are made only for moves that improve, and without hovers
(`search.hovers` false) not at all, so that path computes the same floats as before.

A move is the tuple (change in m, rank, kind, u, v, lengths): `rank` is v's place in
u's neighbour list (-1 for a new trip), so that moves of equal change are tried in the
order they were found; `lengths` are the changed trips' (index, new length in m)
(index -1: a new trip). Point 0 is the depot, and the "prev" / "next" of a point at
either end of a trip.
"""

from __future__ import annotations

import math
from enum import Enum

MIN_GAIN_M = 1e-7  # a move improves when it shortens the total by more


class MoveKind(Enum):
    """What a move does to u (and v). A trip's "head" is its part from the depot to a
    point, its "tail" the part from a point back to the depot."""

    NEW_TRIP = "u alone in a new trip"
    RELOCATE_AFTER = "relocate u just after v"
    RELOCATE_BEFORE = "relocate u just before v"
    SWAP = "swap u and v"
    # 2-opt inside one trip; the move names u and v as (early, late) in flight order
    REVERSE_AFTER_EARLY = "2-opt: reverse the points after early, up to late"
    REVERSE_TO_BEFORE_LATE = "2-opt: reverse the points from early to the one before late"
    # 2-opt* between u's and v's trips, creating the arc (u, v)
    HEAD_U_TAIL_V = "2-opt*: u's head to u, then v's tail from v; v's head, then u's tail"
    HEADS_JOINED = "2-opt*: u's head to u, then v's head reversed; u's tail reversed, then v's tail"
    HEAD_V_TAIL_U = "2-opt*: v's head to v, then u's tail from u; u's head, then v's tail"
    TAILS_JOINED = "2-opt*: u's head, then v's head reversed; u's tail reversed to u, then v's tail"


_TWO_OPT_STAR = (MoveKind.HEAD_U_TAIL_V, MoveKind.HEADS_JOINED, MoveKind.HEAD_V_TAIL_U, MoveKind.TAILS_JOINED)


def improving_moves(search, u: int) -> list:
    """Every improving, range-respecting move that puts u next to one of its neighbours."""
    xs, ys = search.x, search.y
    trip_u = search.trip_of[u]
    visits = search.trips[trip_u]
    at_u = search.position[u]
    prev_u = visits[at_u - 1] if at_u else 0
    next_u = visits[at_u + 1] if at_u + 1 < len(visits) else 0
    # how much u's trip changes when u leaves it (<= 0)
    bridge_m = math.hypot(xs[prev_u] - xs[next_u], ys[prev_u] - ys[next_u])
    removal_m = bridge_m - search.arc_in_m[u] - search.arc_out_m[u]
    moves = []
    change_m = removal_m + 2.0 * search.depot_m[u]
    if change_m < -MIN_GAIN_M and len(visits) > 1:
        hover_u = search.hover_m[u]
        lengths = (
            (trip_u, search.trip_m[trip_u] + removal_m - hover_u),
            (-1, 2.0 * search.depot_m[u] + hover_u),
        )
        moves.append((change_m, -1, MoveKind.NEW_TRIP, u, 0, lengths))
    here = (u, trip_u, at_u, prev_u, next_u, removal_m)
    _moves_to_other_trips(search, here, moves)
    _moves_within_trip(search, here, moves)
    return moves


def _moves_to_other_trips(search, here: tuple, moves: list) -> None:
    """Relocate u before or after v, swap u and v, and the four 2-opt* exchanges creating
    the arc (u, v), for each neighbour v in another trip. One loop for all of them: as two
    loops (relocations and swaps, then 2-opt*) the search took about 8 % longer."""
    u, trip_u, at_u, prev_u, next_u, removal_m = here
    xs, ys, hypot = search.x, search.y, math.hypot
    trip_of, position, trips, hover_m = search.trip_of, search.position, search.trips, search.hover_m
    trip_m, arc_in_m, arc_out_m = search.trip_m, search.arc_in_m, search.arc_out_m
    to_m, hovers = search.to_m, search.hovers
    grow_limit_m = search.grow_limit_m
    threshold = -MIN_GAIN_M
    head_u_tail_v, heads_joined, head_v_tail_u, tails_joined = _TWO_OPT_STAR
    x_u, y_u = xs[u], ys[u]
    x_prev_u, y_prev_u, x_next_u, y_next_u = xs[prev_u], ys[prev_u], xs[next_u], ys[next_u]
    arc_into_u, arc_out_of_u = arc_in_m[u], arc_out_m[u]
    trip_u_m = trip_m[trip_u]
    hover_u = hover_m[u]
    without_u_m = trip_u_m + removal_m - hover_u
    grow_with_u_m = grow_limit_m - hover_u  # a trip u joins may grow this long before u's hover
    # along u's trip: depot .. u, u .. depot, depot .. the point before u, the point after
    # u .. depot; all but the last miscount u's hover (see `_two_opt_star_hover_shift_m`)
    to_u_m = to_m[u]
    from_u_m = trip_u_m - to_u_m
    to_prev_u_m = to_u_m - arc_into_u
    from_next_u_m = from_u_m - arc_out_of_u
    neighbours = search.neighbours[u]
    for v, d_u_v in zip(neighbours, search.neighbour_m[u]):
        trip_v = trip_of[v]
        if trip_v == trip_u:
            continue
        visits = trips[trip_v]
        at_v = position[v]
        prev_v = visits[at_v - 1] if at_v else 0
        next_v = visits[at_v + 1] if at_v + 1 < len(visits) else 0
        arc_into_v, arc_out_of_v = arc_in_m[v], arc_out_m[v]
        x_v, y_v = xs[v], ys[v]
        x_prev_v, y_prev_v, x_next_v, y_next_v = xs[prev_v], ys[prev_v], xs[next_v], ys[next_v]
        trip_v_m = trip_m[trip_v]
        d_u_next_v = hypot(x_u - x_next_v, y_u - y_next_v)
        d_prev_v_u = hypot(x_prev_v - x_u, y_prev_v - y_u)
        # relocate u after v (between v and next_v), before v (between prev_v and v)
        insert_m = d_u_v + d_u_next_v - arc_out_of_v
        change_m = removal_m + insert_m
        if change_m < threshold and trip_v_m + insert_m <= grow_with_u_m:
            lengths = ((trip_u, without_u_m), (trip_v, trip_v_m + insert_m + hover_u))
            moves.append((change_m, neighbours.index(v), MoveKind.RELOCATE_AFTER, u, v, lengths))
        insert_m = d_prev_v_u + d_u_v - arc_into_v
        change_m = removal_m + insert_m
        if change_m < threshold and trip_v_m + insert_m <= grow_with_u_m:
            lengths = ((trip_u, without_u_m), (trip_v, trip_v_m + insert_m + hover_u))
            moves.append((change_m, neighbours.index(v), MoveKind.RELOCATE_BEFORE, u, v, lengths))
        # swap u and v
        change_u_m = (
            hypot(x_prev_u - x_v, y_prev_u - y_v) + hypot(x_v - x_next_u, y_v - y_next_u)
            - arc_into_u - arc_out_of_u
        )  # fmt: skip
        change_v_m = d_prev_v_u + d_u_next_v - arc_into_v - arc_out_of_v
        change_m = change_u_m + change_v_m
        if change_m < threshold:
            if hovers:  # u's trip gains v's hover, v's trip u's
                trade_m = hover_m[v] - hover_u
                change_u_m += trade_m
                change_v_m -= trade_m
            if (change_u_m <= 0 or trip_u_m + change_u_m <= grow_limit_m) and (
                change_v_m <= 0 or trip_v_m + change_v_m <= grow_limit_m
            ):
                lengths = ((trip_u, trip_u_m + change_u_m), (trip_v, trip_v_m + change_v_m))
                moves.append((change_m, neighbours.index(v), MoveKind.SWAP, u, v, lengths))
        # 2-opt*: the new lengths of both trips from the partial lengths (u's and v's hovers
        # miscounted: moved from one trip to the other once the move improves)
        to_v_m = to_m[v]
        from_v_m = trip_v_m - to_v_m
        to_prev_v_m = to_v_m - arc_into_v
        from_next_v_m = from_v_m - arc_out_of_v
        both_m = trip_u_m + trip_v_m
        for kind, new_u_m, new_v_m in (
            (head_u_tail_v, to_u_m + d_u_v + from_v_m,
             to_prev_v_m + hypot(x_prev_v - x_next_u, y_prev_v - y_next_u) + from_next_u_m),
            (heads_joined, to_u_m + d_u_v + to_v_m,
             from_next_u_m + hypot(x_next_u - x_next_v, y_next_u - y_next_v) + from_next_v_m),
            (head_v_tail_u, to_v_m + d_u_v + from_u_m,
             to_prev_u_m + hypot(x_prev_u - x_next_v, y_prev_u - y_next_v) + from_next_v_m),
            (tails_joined, to_prev_u_m + hypot(x_prev_u - x_prev_v, y_prev_u - y_prev_v) + to_prev_v_m,
             from_u_m + d_u_v + from_v_m),
        ):  # fmt: skip
            change_m = new_u_m + new_v_m - both_m
            if change_m < threshold:
                if hovers:
                    shift_m = _two_opt_star_hover_shift_m(kind, hover_u, hover_m[v])
                    new_u_m += shift_m
                    new_v_m -= shift_m
                if (new_u_m <= trip_u_m or new_u_m <= grow_limit_m) and (
                    new_v_m <= trip_v_m or new_v_m <= grow_limit_m
                ):
                    lengths = ((trip_u, new_u_m), (trip_v, new_v_m))
                    moves.append((change_m, neighbours.index(v), kind, u, v, lengths))


def _two_opt_star_hover_shift_m(kind: MoveKind, hover_u: float, hover_v: float) -> float:
    """The task hover as distance that a 2-opt* of this kind moves into u's new trip (and out
    of v's) beyond what the partial lengths of `_moves_to_other_trips` count.

    Those are, along a trip with a point p, depot .. p (`to_m[p]`, p's hover included),
    p .. depot (p's hover left out) and, from them, depot .. the point before p (p's hover
    wrongly included) and the point after p .. depot (right). A move's change in total length
    does not depend on this (every hover stays in one of the two trips), so the correction
    is made only for moves that improve; without hovers it is 0.0 and changes no float."""
    if kind is MoveKind.HEAD_U_TAIL_V:  # v's tail from v lacks v's; v's head to prev_v has it
        return hover_v
    if kind is MoveKind.HEAD_V_TAIL_U:  # the same with u and v exchanged
        return hover_u
    if kind is MoveKind.TAILS_JOINED:  # both heads to the points before have them, both tails lack them
        return -hover_u - hover_v
    return 0.0  # HEADS_JOINED: both heads and both tails count them right


def _moves_within_trip(search, here: tuple, moves: list) -> None:
    """Relocate u, swap, and 2-opt for each neighbour v in u's trip (improving: shorter)."""
    u, trip_u, at_u, prev_u, next_u, removal_m = here
    xs, ys, hypot = search.x, search.y, math.hypot
    trip_of, position, visits = search.trip_of, search.position, search.trips[trip_u]
    arc_in_m, arc_out_m = search.arc_in_m, search.arc_out_m
    threshold, trip_u_m, count = -MIN_GAIN_M, search.trip_m[trip_u], len(visits)
    x_u, y_u, neighbours = xs[u], ys[u], search.neighbours[u]
    for v, d_u_v in zip(neighbours, search.neighbour_m[u]):
        if trip_of[v] != trip_u:
            continue
        at_v = position[v]
        prev_v = visits[at_v - 1] if at_v else 0
        next_v = visits[at_v + 1] if at_v + 1 < count else 0
        if v != prev_u:
            change_m = removal_m + d_u_v + hypot(x_u - xs[next_v], y_u - ys[next_v]) - arc_out_m[v]
            if change_m < threshold:
                lengths = ((trip_u, trip_u_m + change_m),)
                moves.append((change_m, neighbours.index(v), MoveKind.RELOCATE_AFTER, u, v, lengths))
        if v != next_u:
            change_m = removal_m + hypot(xs[prev_v] - x_u, ys[prev_v] - y_u) + d_u_v - arc_in_m[v]
            if change_m < threshold:
                lengths = ((trip_u, trip_u_m + change_m),)
                moves.append((change_m, neighbours.index(v), MoveKind.RELOCATE_BEFORE, u, v, lengths))
        # of u and v, `early` is flown first and `late` second
        if at_u < at_v:
            early, late = u, v
            prev_early, next_early, prev_late, next_late = prev_u, next_u, prev_v, next_v
        else:
            early, late = v, u
            prev_early, next_early, prev_late, next_late = prev_v, next_v, prev_u, next_u
        if next_early == late:
            continue
        into_early, out_of_early = arc_in_m[early], arc_out_m[early]
        into_late, out_of_late = arc_in_m[late], arc_out_m[late]
        change_m = (
            hypot(xs[prev_early] - xs[late], ys[prev_early] - ys[late])
            + hypot(xs[late] - xs[next_early], ys[late] - ys[next_early])
            + hypot(xs[prev_late] - xs[early], ys[prev_late] - ys[early])
            + hypot(xs[early] - xs[next_late], ys[early] - ys[next_late])
            - into_early - out_of_early - into_late - out_of_late
        )  # fmt: skip
        if change_m < threshold:
            lengths = ((trip_u, trip_u_m + change_m),)
            moves.append((change_m, neighbours.index(v), MoveKind.SWAP, u, v, lengths))
        # 2-opt: reverse next_early..late (new arcs (early, late), (next_early, next_late))
        # or early..prev_late (new arcs (prev_early, prev_late), (early, late))
        bridge_m = hypot(xs[next_early] - xs[next_late], ys[next_early] - ys[next_late])
        change_m = d_u_v + bridge_m - out_of_early - out_of_late
        if change_m < threshold:
            lengths = ((trip_u, trip_u_m + change_m),)
            moves.append((change_m, neighbours.index(v), MoveKind.REVERSE_AFTER_EARLY, early, late, lengths))
        bridge_m = hypot(xs[prev_early] - xs[prev_late], ys[prev_early] - ys[prev_late])
        change_m = bridge_m + d_u_v - into_early - into_late
        if change_m < threshold:
            lengths = ((trip_u, trip_u_m + change_m),)
            moves.append(
                (change_m, neighbours.index(v), MoveKind.REVERSE_TO_BEFORE_LATE, early, late, lengths)
            )


def change_then_rank(move) -> tuple:
    """The sort key of moves: the best change first, equal changes in the order found."""
    return move[0], move[1]
