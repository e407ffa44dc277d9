#!/usr/bin/env bash
# Collects the ARS runs of reproduce.sh into docs/results: summary, curves,
# committed policies (each run's best-evaluation policy), learning-curve
# figures, and the committed slow-walk policy's evaluation. Runs missing
# from runs/ are left out (EXCLUDE="run ..." leaves out more).
set -euo pipefail
cd "$(dirname "$0")/../.."
A=./target/release/pmtg-ars
R=docs/results
runs=()
for r in walk-pmtg-seed{0,1,2,3} walk-pmtg-tg25-seed{1,2,3} walk-pmtg-tg25-res01-seed1 walk-pmtg-rand-seed{1,2,3} walk-vanilla-seed{1,2,3} fast-pmtg-seed1 bound-pmtg-seed1 \
    walk-pmtg-tg25-mlp-seed{1,2,3} walk-pmtg-tg25-mlp-step005-seed{1,2,3} walk-pmtg-tg25-rand-seed1 walk-pmtg-tg25-cap055-seed1 fast-pmtg-tg25-seed1 bound-pmtg-tg25-seed1; do
  case " ${EXCLUDE:-} " in *" $r "*) continue ;; esac
  [ -f runs/$r/curve.csv ] && runs+=(runs/$r)
done
python3 $R/summarize.py "${runs[@]}" > $R/summary.txt
for r in "${runs[@]}"; do
  n=$(basename $r)
  cp $r/curve.csv $R/minitaur-$n.csv
  [ -f $r/best-policy.json ] && cp $r/best-policy.json $R/minitaur-$n.best-policy.json
  cp $r/policy.json $R/minitaur-$n.final-policy.json
done
# The committed slow-walk PMTG policy: session 5's 25 s-TG seed 2, best evaluation
# (0.047 m/s); session 4's (env default TG, seed 1) where that run is missing.
if [ -f $R/minitaur-walk-pmtg-tg25-seed2.best-policy.json ]; then
  cp $R/minitaur-walk-pmtg-tg25-seed2.best-policy.json $R/minitaur-walk-pmtg.policy.json
else
  cp $R/minitaur-walk-pmtg-seed1.best-policy.json $R/minitaur-walk-pmtg.policy.json
fi
series() { local out=""; for s in 1 2 3; do [[ " ${runs[*]} " == *" runs/$1-seed$s "* ]] && out="$out,runs/$1-seed$s"; done; echo "${out#,}"; }
args=(--series "PMTG, env default TG=$(series walk-pmtg)")
[ -n "$(series walk-pmtg-tg25)" ] && args+=(--series "PMTG, 25 s walk TG=$(series walk-pmtg-tg25)")
[ -n "$(series walk-pmtg-tg25-mlp)" ] && args+=(--series "PMTG, 25 s walk TG, MLP 64x64=$(series walk-pmtg-tg25-mlp)")
[ -n "$(series walk-pmtg-tg25-mlp-step005)" ] && args+=(--series "PMTG, 25 s walk TG, MLP 64x64, step 0.005=$(series walk-pmtg-tg25-mlp-step005)")
[ -n "$(series walk-pmtg-rand)" ] && args+=(--series "PMTG, randomised=$(series walk-pmtg-rand)")
[ -n "$(series walk-vanilla)" ] && args+=(--series "vanilla=$(series walk-vanilla)")
$A plot --title "Minitaur slow walk (ARS, linear policy, 8 directions)" "${args[@]}" --out $R/minitaur-walk-curves.png
$A plot --title "Minitaur slow walk: evaluation speed error (m/s)" --column eval_speed_error "${args[@]}" --out $R/minitaur-walk-speed-error.png
$A eval --policy $R/minitaur-walk-pmtg.policy.json --gif-every 10 --out runs/eval-walk-pmtg > /dev/null
for f in speed.png tg_frequency.png tg_params.png swing.png summary.json episode.gif; do
  cp runs/eval-walk-pmtg/$f $R/minitaur-walk-pmtg-$f
done
echo finished
