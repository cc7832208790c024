#!/usr/bin/env bash
# Re-makes the README gallery on the CPU (about 70 minutes on one core). Each block is the command
# written under its picture in README.md.
set -euo pipefail
cd "$(dirname "$0")/.."
G=docs/gallery
mkdir -p "$G"
run() { warpsph run "$@" --device cpu --quiet --overwrite; }
run scenes/shock_tube.py --out out/g_tube && warpsph render out/g_tube --field rho --out $G/shock_tube.png
run scenes/wall_shock.py -p dim=2 -p nx=80 --out out/g_wall && warpsph render out/g_wall --field p --out $G/wall_shock.png
run scenes/blast.py -p nx=400 --out out/g_blast && warpsph render out/g_blast --field rho --out $G/blast.png
run scenes/sedov.py -p n=113 --out out/g_sedov && warpsph render out/g_sedov --field rho --out $G/sedov.png
run scenes/noh.py -p n=80 --out out/g_noh && warpsph render out/g_noh --field rho --out $G/noh.png
run scenes/compression_corner.py -p dx=0.02 --out out/g_corner && warpsph render out/g_corner --field p --out $G/compression_corner.png
run scenes/biconvex_airfoil.py -p dx=0.02 --t-end 1.6 --out out/g_airfoil && warpsph render out/g_airfoil --field mach --out $G/biconvex_airfoil.png
run scenes/sphere3d.py -p dx=0.04 -p adapt=false --t-end 0.3 --out out/g_sphere && warpsph render out/g_sphere --field p --out $G/sphere3d.png
run scenes/cylinder.py -p dx=0.04 --t-end 1.5 --out out/g_cylinder && warpsph render out/g_cylinder --field schlieren --out $G/cylinder_schlieren.png
run scenes/double_mach.py -p ny=70 --out out/g_dmr && warpsph render out/g_dmr --field schlieren --out $G/double_mach.png
run scenes/double_mach.py -p ny=100 -p adapt=true --out out/g_dmr_adapt && warpsph render out/g_dmr_adapt --field schlieren --out $G/double_mach_adaptive.png
run scenes/compression_corner.py -p dx=0.02 -p adapt=true --out out/g_corner_adapt && warpsph render out/g_corner_adapt --field div_v --out $G/compression_corner_div_v.png
run scenes/biconvex_airfoil.py -p dx=0.02 -p adapt=true --t-end 1.6 --out out/g_airfoil_adapt && warpsph render out/g_airfoil_adapt --field div_v --out $G/biconvex_airfoil_div_v.png
