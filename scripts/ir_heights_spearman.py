#!/usr/bin/env python3
"""Spearman rank correlation between the brightness temperature under each metaball's centre and
its top height (docs/infrared.md, issue 15), with the top-height percentiles.

Usage: ir_heights_spearman.py BT.asc MODEL.json
BT.asc: the temperatures as an ESRI ASCII grid in the file's stored row order
(gdal_translate -of AAIGrid 'NETCDF:"f.nc":Infrared' BT.asc); no third-party module needed.
"""
import json, math, sys
asc, model = sys.argv[1], sys.argv[2]
lines = open(asc).read().split('\n')
hdr = {}
i = 0
while lines[i].split()[0].isalpha() or lines[i].split()[0].endswith('_value'):
    k, v = lines[i].split()[:2]; hdr[k.lower()] = v; i += 1
W = int(hdr['ncols'])
vals = [float(x) for l in lines[i:] for x in l.split()]
m = json.load(open(model))
vs, px = m['vertical_scale'], m['pixel_size_km']
T, Z, ground = [], [], 0
for b in m['metaballs']:
    x, y, z = b['center']; t = vals[int(math.floor(y)) * W + int(math.floor(x))]
    if math.isnan(t): continue
    T.append(t); Z.append((z + vs * b['radius']) * px); ground += z == 0
def ranks(v):
    idx = sorted(range(len(v)), key=lambda k: v[k]); r = [0.0]*len(v)
    j = 0
    while j < len(idx):
        k = j
        while k + 1 < len(idx) and v[idx[k+1]] == v[idx[j]]: k += 1
        for q in range(j, k+1): r[idx[q]] = (j + k) / 2
        j = k + 1
    return r
rt, rz = ranks(T), ranks(Z); n = len(rt); mt = sum(rt)/n; mz = sum(rz)/n
num = sum((a-mt)*(b-mz) for a, b in zip(rt, rz)); den = math.sqrt(sum((a-mt)**2 for a in rt) * sum((b-mz)**2 for b in rz))
Zs = sorted(Z); q = lambda p: Zs[min(n-1, int(p*(n-1)+0.5))]
print(f"n={n} on_ground={ground} spearman={num/den:.3f} top km p50={q(.5):.1f} p90={q(.9):.1f} p99={q(.99):.1f} max={Zs[-1]:.1f}")
