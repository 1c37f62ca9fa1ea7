#!/usr/bin/env bash
# The main job on the bundled example: check the Ty Colo mission, compile it to standalone
# Prolog and ask that file a question with plain swipl, then plan the report's experiment.
set -euo pipefail
cd "$(dirname "$0")/.."
GZ=.venv/bin/gozone
SWIPL="$(bash scripts/setup-swipl.sh 2>/dev/null)/swipl"
mkdir -p out
say() { printf '\n\033[1m$ %s\033[0m\n' "$*"; }
# validate exits 1 on defects, the proof in the world's included (docs/nets.md): the demo shows
# them and goes on; a usage or internal error (2, 4) still stops it. The bundled missions are
# sized like the report's experiment, smaller than the default safety.errors need: their world is
# UNSAFE (docs/nets.md, "What a safe mission needs"); examples/shoal.yaml is sized for them: SAFE.
verdict() { local rc=0; "$@" || rc=$?; [ "$rc" -le 1 ] || exit "$rc"
            [ "$rc" -eq 0 ] || echo "(exit 1: defects, shown above)"; }

say gozone check examples/ty_colo.yaml
$GZ check examples/ty_colo.yaml

say gozone compile examples/ty_colo.yaml -o out/ty_colo.pl
$GZ compile examples/ty_colo.yaml -o out/ty_colo.pl
echo "wrote out/ty_colo.pl ($(wc -l < out/ty_colo.pl) lines)"

say "swipl out/ty_colo.pl   # the compiled file alone, under plain SWI-Prolog"
"$SWIPL" -q -t halt -g '
    aggregate_all(count, zone(_,_,_), Zones),
    aggregate_all(count, cycle(_,_), Cycles),
    aggregate_all(count, step(_,leg,_,_,_,_,_,_), Legs),
    aggregate_all(count, step(_,transition,_,_,_,_,_,_), Transitions),
    format("facts: ~d zones, ~d cycles, ~d legs, ~d transitions~n", [Zones, Cycles, Legs, Transitions]),
    forall(cycle(C, Zs), format("  cycle ~w: ~w~n", [C, Zs])),
    shortest(a1, c2, Path, Cost),
    format("?- shortest(a1, c2, Path, Cost).~n   Path = ~w, Cost = ~w~n", [Path, Cost]),
    aggregate_all(count, path(a1, c2, _, _), NPaths),
    format("?- path(a1, c2, P, C) has ~d solutions~n", [NPaths])' out/ty_colo.pl

Q="loop small_l 2 times then loop big_l 2 times"   # the report's experiment (section 4)

say gozone query examples/ty_colo.yaml "\"$Q\""
$GZ query examples/ty_colo.yaml "$Q"

say gozone validate examples/ty_colo.yaml "\"$Q\"" --plot out/ty_colo_world.png
verdict $GZ validate examples/ty_colo.yaml "$Q" --plot out/ty_colo_world.png

say gozone net examples/ty_colo.yaml "\"$Q\"" --pnml out/ty_colo.pnml --tina out/ty_colo.net --dot out/ty_colo_net.svg
$GZ net examples/ty_colo.yaml "$Q" --pnml out/ty_colo.pnml --tina out/ty_colo.net --dot out/ty_colo_net.svg

say gozone simulate examples/ty_colo.yaml "\"$Q\"" --plot out/ty_colo.png --log out/ty_colo.csv
$GZ simulate examples/ty_colo.yaml "$Q" --plot out/ty_colo.png --log out/ty_colo.csv

# What a SAFE mission looks like (examples/shoal.yaml): a cycle across a straight shore, sized
# for the default errors, its shoreward leg's isobath with some 90 m of shoal beyond it. Its
# world is SAFE and validate exits 0; then the same flight with a sounder that reads 1.5 m too
# deep from the first West leg on: aborted (exit 1) by the on-line set of possible positions,
# which no position explains; without the set, the capped timeout stops it on the shoal.
say gozone validate examples/shoal.yaml "\"loop shore 2 times\"" --plot out/shoal_world.png
$GZ validate examples/shoal.yaml "loop shore 2 times" --plot out/shoal_world.png

say gozone simulate examples/shoal.yaml "\"loop shore 2 times\"" --plot out/shoal.png
$GZ simulate examples/shoal.yaml "loop shore 2 times" --plot out/shoal.png

say gozone simulate examples/shoal.yaml "\"loop shore 2 times\"" --fault echosounder-bias@110:1.5 --plot out/shoal_lying.png
$GZ simulate examples/shoal.yaml "loop shore 2 times" --fault echosounder-bias@110:1.5 \
    --plot out/shoal_lying.png || [ $? -eq 1 ]

say gozone query examples/bay.yaml "\"visit quay_e, cycle ne then reach dock avoiding cycle c\""
$GZ query examples/bay.yaml "visit quay_e, cycle ne then reach dock avoiding cycle c" | tail -n 4

# From a survey to a mission (issue 11): discover stable cycles on the bundled lake survey,
# cover it, prove the cycles' stability with intervals, then plan, prove and fly the mission.
say gozone discover examples/survey.xyz --isobath 2 3 4 --max-cycles 6 -o out/lake.yaml --plot out/lake_discover.png
$GZ discover examples/survey.xyz --isobath 2 3 4 --max-cycles 6 -o out/lake.yaml --plot out/lake_discover.png

say gozone certify out/lake.yaml --heading-error 0.2 --depth-error 0.005 -o out/lake_certified.yaml
rm -f out/lake_certified.yaml   # certify never overwrites
# exit 1 says that some cycle is not certified (its line says which check failed): the copy
# is written all the same, with certified: false for it
$GZ certify out/lake.yaml --heading-error 0.2 --depth-error 0.005 -o out/lake_certified.yaml || [ $? -eq 1 ]

say gozone query out/lake_certified.yaml "\"survey all\""
$GZ query out/lake_certified.yaml "survey all" | tail -n 3

say gozone validate out/lake_certified.yaml "\"survey all 2 times\""
verdict $GZ validate out/lake_certified.yaml "survey all 2 times"

say gozone simulate out/lake_certified.yaml "\"survey all 2 times\"" --plot out/lake.png
$GZ simulate out/lake_certified.yaml "survey all 2 times" --plot out/lake.png

printf '\nThe simulation plots are %s, %s and %s; the proof of the SAFE mission is %s;\nthe discovery plot is %s\n' \
    "$(pwd)/out/ty_colo.png" "$(pwd)/out/shoal.png" "$(pwd)/out/lake.png" \
    "$(pwd)/out/shoal_world.png" "$(pwd)/out/lake_discover.png"
