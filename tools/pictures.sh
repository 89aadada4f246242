#!/bin/sh
# The pictures of the README and docs/, made by the commands they show (`make pictures`):
# each command runs in a fresh folder on a copy of the bundled files, and its picture is
# copied into docs/. Run it after a change to a picture or to what it shows.
set -eu
ROOT=$(cd "$(dirname "$0")/.." && pwd)
UJTOOL="$ROOT/.venv/bin/ujtool"
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
cp -r "$ROOT/designs" "$ROOT/calibration" "$ROOT/studies" "$ROOT/examples" "$WORK/"
cd "$WORK"
run() { echo "+ ujtool $*" >&2; "$UJTOOL" "$@" > /dev/null; }

run estimate designs/ujtdcr-170.yaml --tendon h1=3 --tendon p0=1.5 --plot shape.png
cp shape.png "$ROOT/docs/estimate-shape.png"
run design parts designs/ujtdcr-170-fab.yaml --out parts --tendon p0=3
cp parts/assembly.png "$ROOT/docs/design-assembly.png"
cp parts/joint.png "$ROOT/docs/joint-geometry.png"
run design routing designs/locomotion-helix.yaml --helix-pitch 75 --tube-inner-diameter 21 \
    --out loco-75.yaml --report report-75
cp report-75/helix.png "$ROOT/docs/design-routing-helix.png"
run locomote loco-75.yaml --tube-inner-diameter 21 --frequency 0.33 --amplitude 30 \
    --check-numerics --max-slope --out run-75 --plot roll.png
cp roll.png "$ROOT/docs/locomote-roll.png"
run design for-tube designs/locomotion-helix.yaml --tube-inner-diameter 21 --slope 30 \
    --trials 48 --out studies/for-tube-21mm-30deg --plot for-tube.png
cp for-tube.png "$ROOT/docs/for-tube-pareto.png"
run actuate designs/ujtdcr-170.yaml --trajectory mixed --peak 4 --steps 3 --hold 1.2 \
    --dry-run --plot plan.png
cp plan.png "$ROOT/docs/actuate-plan.png"
run dataset designs/ujtdcr-170.yaml --run calibration/raw-example/run \
    --fbgs calibration/raw-example/shapes.txt --fbgs-utc-offset 1 \
    --mocap calibration/raw-example/take.csv --mocap-utc-offset -5 --out raw-ds \
    --plot alignment.png
cp alignment.png "$ROOT/docs/dataset-alignment.png"
run calibrate designs/ujtdcr-170.yaml calibration/example --out calibrated.yaml --report report
cp report/tip_error.png "$ROOT/docs/calibration-tip-error.png"
run simulate designs/ujtdcr-170.yaml --out dataset-db --effect dead_band=0.5 --steps 5 --seed 7
run diagnose designs/ujtdcr-170.yaml dataset-db --out augmented.yaml --report report-db
cp report-db/step1_dead_band.png "$ROOT/docs/diagnose-dead-band.png"
run inverse designs/tdcr-3seg.yaml --input examples/circle.csv --out circle-d.csv --plot path.png
cp path.png "$ROOT/docs/inverse-path.png"
run workspace designs/ujtdcr-170.yaml --plot ws.png
cp ws.png "$ROOT/docs/workspace.png"
run sweep studies/loco-helix.yaml --out loco-helix.parquet --plot loco-helix.png --pareto helix.turns,-helix.lead_mm
cp loco-helix.png "$ROOT/docs/sweep-pareto.png"
echo "wrote the pictures into $ROOT/docs" >&2
