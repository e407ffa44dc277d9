#!/usr/bin/env bash
# Collects the ARS runs of reproduce.sh into docs/results: summary, curves,
# committed policies, learning-curve figures, and each policy's evaluation.
set -euo pipefail
cd "$(dirname "$0")/../.."
A=./target/release/pmtg-ars
R=docs/results
WALK_RUN=${WALK_RUN:-runs/walk-pmtg-seed3}   # the slow-walk PMTG run committed as minitaur-walk-pmtg (the one that met the bar)
runs=()
for r in walk-pmtg-seed{1,2,3} walk-pmtg-s2tg-seed{1,2,3} walk-vanilla-seed{1,2,3} fast-pmtg-seed1 bound-pmtg-seed1; do
  case " ${EXCLUDE:-} " in *" $r "*) continue ;; esac   # EXCLUDE="run ...": leave out (e.g. still running)
  [ -f runs/$r/curve.csv ] && runs+=(runs/$r)
done
python3 $R/summarize.py "${runs[@]}" > $R/summary.txt
for r in "${runs[@]}"; do cp $r/curve.csv $R/minitaur-$(basename $r).csv; done
[ -f $WALK_RUN/curve.csv ] && cp $WALK_RUN/policy.json $R/minitaur-walk-pmtg.policy.json
[ -f runs/walk-vanilla-seed1/curve.csv ] && cp runs/walk-vanilla-seed1/policy.json $R/minitaur-walk-vanilla.policy.json
[[ " ${runs[*]} " == *" runs/fast-pmtg-seed1 "* ]] && cp runs/fast-pmtg-seed1/policy.json $R/minitaur-fast-pmtg.policy.json
[[ " ${runs[*]} " == *" runs/bound-pmtg-seed1 "* ]] && cp runs/bound-pmtg-seed1/policy.json $R/minitaur-bound-pmtg.policy.json
series() { local out=""; for s in 1 2 3; do [[ " ${runs[*]} " == *" runs/$1-seed$s "* ]] && out="$out,runs/$1-seed$s"; done; echo "${out#,}"; }
args=(--series "PMTG, re-optimised TG=$(series walk-pmtg)")
[ -n "$(series walk-pmtg-s2tg)" ] && args+=(--series "PMTG, session-2 TG=$(series walk-pmtg-s2tg)")
[ -n "$(series walk-vanilla)" ] && args+=(--series "vanilla=$(series walk-vanilla)")
$A plot --title "Minitaur slow walk on the matched model (ARS, linear policy, 8 directions)" "${args[@]}" --out $R/minitaur-walk-curves.png
$A plot --title "Minitaur slow walk on the matched model: evaluation speed error (m/s)" --column eval_speed_error "${args[@]}" --out $R/minitaur-walk-speed-error.png
fb=()
[[ " ${runs[*]} " == *" runs/fast-pmtg-seed1 "* ]] && fb+=(--series "fast walk=runs/fast-pmtg-seed1")
[[ " ${runs[*]} " == *" runs/bound-pmtg-seed1 "* ]] && fb+=(--series "bound=runs/bound-pmtg-seed1")
[ ${#fb[@]} -gt 0 ] && $A plot --title "Minitaur fast walk (0.8 m/s) and bound on the matched model (ARS, PMTG)" "${fb[@]}" --out $R/minitaur-fast-bound-curves.png
for p in walk-pmtg walk-vanilla fast-pmtg bound-pmtg; do
  [ -n "${SKIP_EVAL:-}" ] && break
  [ "$p" = fast-pmtg ] && [[ " ${runs[*]} " != *" runs/fast-pmtg-seed1 "* ]] && continue
  [ "$p" = bound-pmtg ] && [[ " ${runs[*]} " != *" runs/bound-pmtg-seed1 "* ]] && continue
  $A eval --policy $R/minitaur-$p.policy.json --gif-every 10 --out runs/eval-$p > /dev/null
  for f in speed.png tg_params.png swing.png summary.json episode.gif; do
    [ -f runs/eval-$p/$f ] && cp runs/eval-$p/$f $R/minitaur-$p-$f
  done
done
echo finished
