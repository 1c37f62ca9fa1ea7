/*  Go-Zone mission rules: moves, paths and shortest paths between zones.

    This file is two things at once:

    - a module of its own, loadable with `swipl prolog/gozone.pl` (it then knows no mission
      and every query fails);
    - the rules that `gozone compile` copies, below a module header of the mission's own and
      the mission's facts, into one self-contained Prolog file.

    The sections are delimited by the `%% gozone:` marker lines; reasoning/compiler.py relies on
    them. Facts a mission provides (all generated, never written by hand):

      mission_name(Name)                          the mission's name
      zone_ix(Ix, Zone, East, North)              position in metres, and a dense index
      zone_cycle(Zone, Cycle)                     cycle membership
      cycle(Cycle, Zones)                         zones of a cycle in leg order
      step(Step, Kind, From, To, Cycle, Heading, Until, Cost)
                                                  one direct move; Kind is leg or transition,
                                                  Cycle is none for a transition
      zone_count(N)                               number of zones
      adj(Ix, [ToIx-Cost-Step, ...])              outgoing moves by index (derived from step/8)

    The engine (reasoning/engine.py) consults the header, declarations and rules, then passes
    the facts through janus as data to assert_facts/1, which is faster than consulting them as
    text; `gozone compile` writes the very same facts as text.

    Until terms: elapsed(S), elapsed_as(From, To), elapsed_as(From, To, Default),
    crosses(Depth, Going) with Going one of deeper, shallower, either.
*/

%% gozone: header
:- module(gozone,
          [ travel/5,                   % ?From, ?To, ?Heading, ?Until, ?Cost
            path/4,                     % ?From, ?To, -Path, -Cost
            shortest/4,                 % +From, +To, -Path, -Cost
            shortest/5,                 % +From, +To, +Avoid, -Path, -Cost
            zone/3, zone_cycle/2, cycle/2, step/8, mission_name/1
          ]).
%% gozone: declarations
:- use_module(library(lists)).
:- use_module(library(error)).

:- dynamic
    mission_name/1, zone_cycle/2, cycle/2, step/8,
    zone_ix/4, zone_count/1, adj/2.
%% gozone: rules

%!  zone(?Zone, ?East, ?North) is nondet.
%
%   Zone is at East, North metres from the mission origin.

zone(Zone, East, North) :-
    zone_ix(_, Zone, East, North).

%!  travel(?From, ?To, ?Heading, ?Until, ?Cost) is nondet.
%
%   One direct move from zone From to zone To: a leg of a cycle or a transition. Heading is in
%   nautical degrees, Until the arrival condition, Cost the expected duration in seconds.

travel(From, To, Heading, Until, Cost) :-
    step(_, _, From, To, _, Heading, Until, Cost).

%!  path(?From, ?To, -Path, -Cost) is nondet.
%
%   Path is a list of zones [From, ..., To] without repetition, each joined to the next by a
%   travel/5 move; Cost is the sum of their costs. Enumerates every such path on
%   backtracking (exponentially many: use shortest/4 to find the best one).
%
%   One answer per sequence of moves, not per zone list: where two moves join the same
%   two zones (a leg and a transition, or two transitions), the same Path comes once per
%   move, each with its own Cost. For the zone lists alone, ask
%   `distinct(Path, path(From, To, Path, _))`.

path(From, To, Path, Cost) :-
    zone_ix(_, From, _, _),
    path_(From, To, [From], Reversed, 0, Cost),
    reverse(Reversed, Path).

path_(To, To, Visited, Visited, Cost, Cost).
path_(Here, To, Visited, Path, Cost0, Cost) :-
    travel(Here, Next, _, _, C),
    \+ memberchk(Next, Visited),
    Cost1 is Cost0 + C,
    path_(Next, To, [Next|Visited], Path, Cost1, Cost).

%!  shortest(+From, +To, -Path, -Cost) is semidet.
%
%   Path is a minimal-cost path from From to To (see path/4). Fails when To cannot be reached.

shortest(From, To, Path, Cost) :-
    shortest(From, To, [], Path, Cost).

%!  shortest(+From, +To, +Avoid, -Path, -Cost) is semidet.
%
%   As shortest/4, but the path never enters a zone of the list Avoid (From itself may be in
%   it: the vehicle is there already). Fails when To is avoided or cannot be reached. Runs
%   Dijkstra's search with a pairing heap, stopping as soon as To is settled: no path is
%   enumerated.

%   (A* with the straight-line heuristic was tried: on grid-like missions it settles nearly
%   as many zones as Dijkstra and costs twice as much per zone, so plain Dijkstra it is.)

shortest(From, To, Avoid, Path, Cost) :-
    must_be(atom, From),
    must_be(atom, To),
    must_be(list(atom), Avoid),
    zone_ix(S, From, _, _),
    zone_ix(T, To, _, _),
    zones_ix(Avoid, AvoidIx),
    route_ix(S, [T], AvoidIx, PathIx, _Steps, Cost),
    maplist(ix_zone, PathIx, Path).

zones_ix([], []).
zones_ix([Z|Zs], Ixs) :-
    (   zone_ix(I, Z, _, _)
    ->  Ixs = [I|Ixs1]
    ;   Ixs = Ixs1                      % an unknown zone is never entered anyway
    ),
    zones_ix(Zs, Ixs1).

ix_zone(I, Z) :-
    zone_ix(I, Z, _, _).

%!  route_ix(+Source, +Targets, +Avoid, -Path, -Steps, -Cost) is semidet.
%
%   The engine behind shortest/5, on zone indices: a minimal-cost route from Source to the
%   nearest of Targets (a non-empty list), entering no index of Avoid. Path lists the zone
%   indices, Steps the step/8 identifiers used, Cost their total. The Python side calls this
%   through janus with integers only.

route_ix(S, Targets, Avoid, Path, Steps, Cost) :-
    must_be(integer, S),
    must_be(list(integer), Targets),
    must_be(list(integer), Avoid),
    zone_count(N),
    functor(Best, best, N),             % Best[I]: cost of the best route to I found so far
    functor(Prev, prev, N),             % Prev[I]: J-Step, the move that reached I
    functor(Mark, mark, N),             % Mark[I]: avoid, target or closed; unbound: open
    mark_all(Targets, Mark, target),
    mark_all(Avoid, Mark, avoid),       % an avoided target is no target
    (   arg(S, Mark, M0), M0 == target
    ->  Path = [S], Steps = [], Cost = 0
    ;   setarg(S, Mark, closed),        % leaving S; it may be avoided, but is not entered
        setarg(S, Best, 0),
        adj(S, Out),
        relax(Out, 0, Best, Prev, Mark, nil, Heap1),
        nearest(Heap1, Best, Prev, Mark, Goal),
        arg(Goal, Best, Cost),
        back(Goal, S, Prev, [Goal], Path, [], Steps)
    ).

%   A pairing heap of zone indices keyed by numbers: nil, or t(Key, Ix, Subheaps). It is
%   library(heaps) specialised to numeric keys, whose comparison `optimise` compiles inline;
%   the searches spend most of their time here.

heap_push(nil, K, I, t(K, I, [])) :- !.
heap_push(H, K, I, H1) :-
    heap_meld(t(K, I, []), H, H1).

heap_pop(t(_, I, Subs), I, H) :-
    heap_pairs(Subs, H).

heap_meld(t(K1, I1, S1), t(K2, I2, S2), H) :-
    (   K1 < K2
    ->  H = t(K1, I1, [t(K2, I2, S2)|S1])
    ;   H = t(K2, I2, [t(K1, I1, S1)|S2])
    ).

heap_pairs([], nil).
heap_pairs([H], H) :- !.
heap_pairs([A, B|Hs], H) :-
    heap_meld(A, B, AB),
    heap_pairs(Hs, Rest),
    (   Rest == nil
    ->  H = AB
    ;   heap_meld(AB, Rest, H)
    ).

mark_all([], _, _).
mark_all([I|Is], Mark, Value) :-
    setarg(I, Mark, Value),
    mark_all(Is, Mark, Value).

%   nearest(+Heap, ...): settle zones in cost order until a target comes out (fails when
%   the heap runs dry first).
nearest(Heap0, Best, Prev, Mark, Goal) :-
    heap_pop(Heap0, I, Heap1),
    arg(I, Mark, M),
    (   M == target
    ->  Goal = I
    ;   M == closed
    ->  nearest(Heap1, Best, Prev, Mark, Goal)
    ;   setarg(I, Mark, closed),
        arg(I, Best, G),
        adj(I, Out),
        relax(Out, G, Best, Prev, Mark, Heap1, Heap2),
        nearest(Heap2, Best, Prev, Mark, Goal)
    ).

%   relax(+Moves, +G, ...): offer each move out of the zone just closed (reached at cost G).
relax([], _, _, _, _, Heap, Heap).
relax([J-C-E|Moves], G, Best, Prev, Mark, Heap0, Heap) :-
    arg(J, Mark, M),
    (   nonvar(M), M \== target
    ->  Heap1 = Heap0                   % closed or avoided
    ;   G1 is G + C,
        arg(J, Best, GJ),
        (   var(GJ)
        ->  true
        ;   G1 < GJ
        )
    ->  setarg(J, Best, G1),
        setarg(J, Prev, E),
        heap_push(Heap0, G1, J, Heap1)
    ;   Heap1 = Heap0
    ),
    relax(Moves, G, Best, Prev, Mark, Heap1, Heap).

%   back(+I, +S, +Prev, ...): follow the recorded moves from I back to the source S.
back(S, S, _, Path, Path, Steps, Steps) :- !.
back(I, S, Prev, Path0, Path, Steps0, Steps) :-
    arg(I, Prev, E),
    step(E, _, From, _, _, _, _, _),
    zone_ix(J, From, _, _),
    back(J, S, Prev, [J|Path0], Path, [E|Steps0], Steps).

%!  costs_ix(+Source, +Targets, +Avoid, -Costs) is det.
%
%   Costs of the minimal-cost routes from Source to each of Targets (a list of indices),
%   entering no index of Avoid, in the order of Targets; -1 for a target that cannot be
%   reached. One Dijkstra search that stops once every target is settled.

costs_ix(S, Targets, Avoid, Costs) :-
    must_be(integer, S),
    must_be(list(integer), Targets),
    must_be(list(integer), Avoid),
    zone_count(N),
    functor(Best, best, N),
    functor(Prev, prev, N),
    functor(Mark, mark, N),
    mark_all(Avoid, Mark, avoid),
    setarg(S, Best, 0),
    setarg(S, Mark, closed),
    sort(Targets, Distinct),
    exclude(==(S), Distinct, Others),
    exclude(avoided(Mark), Others, Pending),  % an avoided target stays unreachable (-1)
    length(Pending, Left),
    mark_all(Pending, Mark, target),
    adj(S, Out),
    relax(Out, 0, Best, Prev, Mark, nil, Heap1),
    settle(Left, Heap1, Best, Prev, Mark),
    maplist(final_cost(Best, S), Targets, Costs).

avoided(Mark, I) :-
    arg(I, Mark, M),
    M == avoid.

settle(0, _, _, _, _) :- !.
settle(Left, Heap0, Best, Prev, Mark) :-
    (   heap_pop(Heap0, I, Heap1)
    ->  arg(I, Mark, M),
        (   M == closed
        ->  settle(Left, Heap1, Best, Prev, Mark)
        ;   (   M == target -> Left1 is Left - 1 ; Left1 = Left ),
            setarg(I, Mark, closed),
            arg(I, Best, G),
            adj(I, Out),
            relax(Out, G, Best, Prev, Mark, Heap1, Heap2),
            settle(Left1, Heap2, Best, Prev, Mark)
        )
    ;   true                            % nothing left to explore
    ).

final_cost(_, S, S, 0) :- !.
final_cost(Best, _, T, C) :-
    arg(T, Best, C0),
    (   var(C0) -> C = -1 ; C = C0 ).

%!  assert_facts(+Facts) is det.
%
%   Add a mission's facts to this module. Facts is a list of Name-Rows pairs as the engine
%   passes them through janus: each row a -(Arg, ...) term, names as atoms (or strings, made
%   atoms here), compound arguments as -(Functor, Arg, ...), lists as lists. Only the
%   compiler's output reaches this predicate, never user text.

assert_facts(Facts) :-
    must_be(list, Facts),
    forall(member(Name-Rows, Facts),
           (   atom_string(Functor, Name),
               maplist(assert_row(Functor), Rows)
           )).

assert_row(Functor, Row) :-
    Row =.. [_|Args0],
    maplist(fact_value, Args0, Args),
    Fact =.. [Functor|Args],
    assertz(Fact).

fact_value(S, A) :-
    string(S),
    !,
    atom_string(A, S).
fact_value(L0, L) :-
    is_list(L0),
    !,
    maplist(fact_value, L0, L).
fact_value(T0, T) :-
    compound(T0),
    compound_name_arguments(T0, -, [F|As0]),
    (   atom(F)
    ->  Name = F
    ;   string(F)
    ->  atom_string(Name, F)
    ),
    !,
    maplist(fact_value, As0, As),
    T =.. [Name|As].
fact_value(X, X).
