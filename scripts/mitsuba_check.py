#!/usr/bin/env python3
"""Cross-check catoptric against Mitsuba 3 on one scene.

    python scripts/mitsuba_check.py SCENE.toml [--out DIR] [--spp N] [--passes K] [--catoptric BIN]

1. `catoptric export mitsuba` writes the unlit view of frame 0 (emissive albedo, perfect mirror);
   `catoptric render --unlit` renders the same view with the reference (SPP stratified samples and
   the pixel-centre attribute buffers) and the forward renderer.
2. Colour: Mitsuba renders K independent passes and catoptric M independent jittered-stratified
   runs; per pixel the difference of the means over its standard error (both variances of the
   mean) is Mitsuba's two-sided Z-test, Šidák-corrected over all pixels and channels at
   significance 0.01, with Student's t (Welch–Satterthwaite degrees of freedom) in place of the
   normal because both variances come from a few passes.
3. Geometry: through every pixel centre Mitsuba's `scene.ray_intersect` finds the mirror, the ray
   is reflected about the shading normal and traced again; the object and the point it hits are
   compared with catoptric's object-id and source-point buffers.
4. Writes summary.json, difference images, colour_failures_*.png (where the colour test rejects),
   and prints the verdicts. Exit code 1 when the geometry or the colour check fails.
"""
import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np
import drjit as dr
import mitsuba as mi


def pick_variant(wanted):
    mi.set_variant(wanted)
    return wanted


def read_exr(path):
    return np.array(mi.Bitmap(path), dtype=np.float64)


def write_png(path, rgb):
    """Linear RGB to an 8-bit sRGB PNG (mi.util.write_bitmap applies the sRGB curve itself)."""
    img = np.clip(rgb, 0.0, 1.0)
    mi.util.write_bitmap(path, img.astype(np.float32))


def grey_under(rgb):
    """The image as dimmed linear grey, for marking pixels over it."""
    return np.repeat(rgb.mean(axis=2, keepdims=True), 3, axis=2) * 0.3


def log(msg):
    print(f"[mitsuba_check] {msg}", file=sys.stderr, flush=True)


def run(cmd):
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)


class LitModel:
    """catoptric's lit shading (src/shade.rs), evaluated with Mitsuba's own scene:

        no lights:  L = ρ(uv)
        lights:     L = ρ(uv) · (k_a + Σ_l V_l · I_l · max(0, n'·l̂) / d_l²)

    ρ is Mitsuba's `eval_diffuse_reflectance` (its bitmap lookup of the exported texture); the sum
    is π · `bsdf.eval` (two-sided diffuse: ρ/π · cos θ with the interpolated normal, zero when the
    light is on the other side from the viewer) times the emitter's own `sample_direction`
    (`point`: I/d², `directional`: its irradiance); V_l is Mitsuba's `ray_test` from
    `spawn_ray_to` the light, for lights with shadows. No path is traced beyond the one mirror
    bounce: Mitsuba's path tracer has no ambient term and would add interreflection, which
    catoptric does not simulate, so this is the integrator of catoptric's model built from
    Mitsuba's parts."""

    def __init__(self, scene, meta):
        self.scene = scene
        self.ctx = mi.BSDFContext()
        self.ambient = meta["ambient"]
        by_id = {e.id(): e for e in scene.emitters()}
        self.lights = [(by_id[f"light_{k}"], l["shadows"]) for k, l in enumerate(meta["lights"])]
        self.env = scene.environment()

    def environment(self, si):
        """The environment's radiance along a ray that left the scene (si from the miss)."""
        return np.zeros(3) if self.env is None else np.array(self.env.eval(si), dtype=np.float64)

    def reflective(self, si):
        """Whether a mirror hit is on its reflective face (the conductor of the twosided BSDF)."""
        bs, _ = si.bsdf().sample(self.ctx, si, 0.5, mi.Point2f(0.5, 0.5))
        return bool(mi.has_flag(bs.sampled_type, mi.BSDFFlags.DeltaReflection))

    def mirror_back(self, si):
        """The mirror's other face: its area emitter (catoptric's unlit grey)."""
        e = si.emitter(self.scene)
        return np.zeros(3) if e is None else np.array(e.eval(si), dtype=np.float64)

    def on_texture_edge(self, si, tol, reach):
        """Whether the albedo jumps by more than `tol` within the hit's uncertainty: 1e-5 in uv
        (f32 against f64 uv), or `reach` on the surface (twice the distance between Mitsuba's
        and catoptric's points of a reflected pixel: a tessellated mirror's normals move them
        apart) converted to uv by the surface's tangents."""
        if not bool(si.is_valid()):
            return False
        bsdf = si.bsdf()
        here = np.array(bsdf.eval_diffuse_reflectance(si), dtype=np.float64)
        u0, v0 = float(si.uv[0]), float(si.uv[1])  # copies (si.uv is a view of the record)
        tangent = min(float(dr.norm(si.dp_du)), float(dr.norm(si.dp_dv)))
        du = max(1e-5, reach / tangent if tangent > 0.0 else 0.0)
        for d in ((du, 0.0), (-du, 0.0), (0.0, du), (0.0, -du)):
            si.uv = mi.Point2f(u0 + d[0], v0 + d[1])
            there = np.array(bsdf.eval_diffuse_reflectance(si), dtype=np.float64)
            if np.abs(there - here).max() > tol:
                return True
        return False

    def shade(self, si):
        """(radiance, bit mask of the lights that reach the point, smallest |cos θ| of a light
        on the viewer's side)."""
        bsdf = si.bsdf()
        albedo = np.array(bsdf.eval_diffuse_reflectance(si), dtype=np.float64)
        if not self.lights:
            return albedo, 0, np.inf
        total = albedo * self.ambient
        bits, min_cos = 0, np.inf
        side = float(mi.Frame3f.cos_theta(si.wi))
        for b, (em, shadows) in enumerate(self.lights):
            ds, spec = em.sample_direction(si, mi.Point2f(0.5, 0.5))
            wo = si.to_local(ds.d)
            cos = float(mi.Frame3f.cos_theta(wo))
            if cos * side <= 0.0:
                continue
            min_cos = min(min_cos, abs(cos))
            if shadows and bool(self.scene.ray_test(si.spawn_ray_to(ds.p))):
                continue
            bits |= 1 << b
            total = total + np.pi * np.array(bsdf.eval(self.ctx, si, wo), dtype=np.float64) * np.array(spec, dtype=np.float64)
        return total, bits, min_cos


def lit_verdicts(a, out, w, h, mi_lit, lit_rgb, mi_seen, cat_obj, on_mirror, lit_bits, min_cos, meta_lit,
                 on_texture_edge):
    """Compares catoptric's lit pixel-centre frames with LitModel's, and sorts each rejected pixel
    (a channel off by more than the tolerance, relative to 1 + |L|) by the discontinuity that
    explains it: an object edge within a pixel (or a different object: the geometry check's
    pixels), a shadow edge within a pixel (a neighbour reached by a different set of lights), a
    terminator (a light within `--terminator-cos` of the surface's horizon, where catoptric lifts
    the shadow ray's origin off the facet and Mitsuba offsets it along the facet's normal), a
    texture discontinuity (a checker's or nearest-filtered texel's edge within 1e-5 in uv of the
    hit, where f32 and f64 uv fall on different sides: `on_texture_edge(k)`), or nothing. The reference passes when nothing is unexplained and at most `--lit-max-rejected`
    of the pixels are rejected."""
    n = w * h

    def differs_nearby(v):
        v = v.reshape(h, w)
        pad = np.pad(v, 1, mode="edge")
        d = np.zeros((h, w), dtype=bool)
        for dy in range(3):
            for dx in range(3):
                d |= pad[dy:dy + h, dx:dx + w] != v
        return d.ravel()

    edge = differs_nearby(mi_seen) | differs_nearby(on_mirror) | (mi_seen != cat_obj)
    shadow_edge = differs_nearby(lit_bits) & ~edge
    terminator = (min_cos < a.terminator_cos) & ~edge & ~shadow_edge
    res = {
        "lit_lights": len(meta_lit["lights"]),
        "lit_shadowed_lights": sum(1 for l in meta_lit["lights"] if l["shadows"]),
        "lit_tolerance": a.lit_tolerance,
    }
    write_png(os.path.join(out, "lit_mitsuba.png"), mi_lit.reshape(h, w, 3))
    for method, rgb in lit_rgb.items():
        ours = rgb.reshape(n, 3)
        d = np.abs(ours - mi_lit)
        reject = (d > a.lit_tolerance * (1.0 + np.abs(mi_lit))).any(axis=1)
        res[f"lit_{method}_rejected_pixels"] = int(reject.sum())
        res[f"lit_{method}_within_0.01"] = float((d <= 0.01).all(axis=1).mean())
        if method == "forward":
            # Its vertices are exact but its pixels interpolate between them (the displacement
            # error): its rejections are the method's, reported, not sorted.
            continue
        cats = {
            "object_edge": int((reject & edge).sum()),
            "shadow_edge": int((reject & shadow_edge).sum()),
            "terminator": int((reject & terminator).sum()),
        }
        unexplained = reject & ~edge & ~shadow_edge & ~terminator
        texture_edge = np.zeros(n, dtype=bool)
        for k in np.nonzero(unexplained)[0]:
            texture_edge[k] = on_texture_edge(int(k))
        unexplained &= ~texture_edge
        cats["texture_edge"] = int(texture_edge.sum())
        cats["unexplained"] = int(unexplained.sum())
        res[f"lit_{method}_rejected_by_cause"] = cats
        res[f"lit_{method}_max_error_accepted"] = float(d[~reject].max()) if (~reject).any() else 0.0
        res[f"lit_{method}_unexplained_pixels"] = [
            (int(k % w), int(k // w), [float(x) for x in ours[k]], [float(x) for x in mi_lit[k]])
            for k in np.nonzero(unexplained)[0][:20]]
        grey = grey_under(mi_lit.reshape(h, w, 3))
        m = reject.reshape(h, w)
        grey[m] = [1.0, 0.6, 0.0]
        grey[unexplained.reshape(h, w)] = [1.0, 0.0, 0.0]
        write_png(os.path.join(out, f"lit_rejections_{method}.png"), grey)
    res["lit_pass"] = bool(res["lit_reference_rejected_by_cause"]["unexplained"] == 0
                           and res["lit_reference_rejected_pixels"] <= a.lit_max_rejected * n)
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene")
    ap.add_argument("--out", default=None)
    ap.add_argument("--spp", type=int, default=64, help="Mitsuba samples per pixel per pass")
    ap.add_argument("--passes", type=int, default=8)
    ap.add_argument("--catoptric-spp", type=int, default=64, help="catoptric samples per pixel per run")
    ap.add_argument("--catoptric-runs", type=int, default=4, help="independent jittered catoptric runs")
    ap.add_argument("--catoptric", default=os.environ.get("CATOPTRIC_BIN", "target/release/catoptric"))
    ap.add_argument("--alpha", type=float, default=0.01)
    ap.add_argument("--no-strict", dest="strict", action="store_false",
                    help="exit 0 even when a check fails (the verdicts stay in summary.json)")
    ap.add_argument("--precision-floor", type=float, default=1e-3,
                    help="relative standard-error floor of the Z-test (f32 rounding)")
    ap.add_argument("--variant", default="scalar_rgb",
                    help="Mitsuba variant (llvm_ad_rgb is faster where its JIT works on this CPU)")
    ap.add_argument("--point-tolerance", type=float, default=None,
                    help="source-point bound (scene units); default 1e-4 for a sphere, else from the mesh")
    ap.add_argument("--lit-tolerance", type=float, default=2e-3,
                    help="lit view: per-channel bound on |catoptric − Mitsuba| / (1 + |Mitsuba|)")
    ap.add_argument("--terminator-cos", type=float, default=0.05,
                    help="lit view: |cos θ| of a light below which a rejection is put down to the terminator")
    ap.add_argument("--lit-max-rejected", type=float, default=0.01,
                    help="lit view: the largest share of pixels the reference may have rejected (all explained)")
    a = ap.parse_args()

    name = os.path.splitext(os.path.basename(a.scene))[0]
    out = a.out or os.path.join("reports", name, "mitsuba")
    os.makedirs(out, exist_ok=True)
    exp = os.path.join(out, "export")
    cat = os.path.join(out, "catoptric")
    run([a.catoptric, "export", "mitsuba", a.scene, "--out", exp, "--spp", str(a.spp)])
    t0 = time.perf_counter()
    for r in range(a.catoptric_runs):
        run([a.catoptric, "render", a.scene, "--method", "reference", "--unlit", "--frames", "0",
             "--spp", str(a.catoptric_spp), "--seed", str(r), "--out", os.path.join(out, f"catoptric_run{r}")])
    t_cat_wall = (time.perf_counter() - t0) / a.catoptric_runs
    run([a.catoptric, "render", a.scene, "--method", "reference", "--unlit", "--frames", "0", "--out", cat])
    run([a.catoptric, "render", a.scene, "--method", "forward", "--unlit", "--frames", "0", "--out", cat])
    # The lit view: the scene's own lights, pixel centres, both renderers.
    exp_lit = os.path.join(out, "export_lit")
    cat_lit = os.path.join(out, "catoptric_lit")
    run([a.catoptric, "export", "mitsuba", a.scene, "--lit", "--out", exp_lit, "--spp", "1"])
    for method in ("reference", "forward"):
        run([a.catoptric, "render", a.scene, "--method", method, "--frames", "0", "--out", cat_lit])
    meta = json.load(open(os.path.join(exp, "export.json")))
    meta_lit = json.load(open(os.path.join(exp_lit, "export.json")))
    ref_dir = os.path.join(cat, "reference", "frame_0000")
    fwd_dir = os.path.join(cat, "forward", "frame_0000")
    cat_timing = json.load(open(os.path.join(ref_dir, "frame.json")))
    # All of catoptric's buffers are read before Mitsuba renders (reading an EXR with mi.Bitmap
    # after mi.render and many ray_intersect calls was seen to hang in Mitsuba 3.9.1).
    variant = pick_variant(a.variant)
    buf = {(d, f): read_exr(os.path.join(d, f)) for d in (ref_dir, fwd_dir)
           for f in ("rgb.exr", "object_id.exr", "source_point.exr")}
    lit_rgb = {m: read_exr(os.path.join(cat_lit, m, "frame_0000", "rgb.exr"))[:, :, :3]
               for m in ("reference", "forward")}
    runs = np.stack([read_exr(os.path.join(out, f"catoptric_run{r}", "reference", "frame_0000", "rgb.exr"))[:, :, :3]
                     for r in range(a.catoptric_runs)])
    cat_mean = runs.mean(axis=0)
    cat_var_mean = runs.var(axis=0, ddof=1) / a.catoptric_runs

    log(f"variant {variant}, rendering {a.passes} passes of {a.spp} spp")
    scene = mi.load_file(os.path.join(exp, "scene.xml"))
    # Loaded before any render too (its textures are EXR bitmaps: loading it after mi.render hung).
    scene_lit = mi.load_file(os.path.join(exp_lit, "scene.xml"))

    # Colour: K independent passes.
    t0 = time.perf_counter()
    passes = []
    for k in range(a.passes):
        img = mi.render(scene, spp=a.spp, seed=k)
        passes.append(np.array(img, dtype=np.float64)[:, :, :3])
    t_mi = time.perf_counter() - t0
    stack = np.stack(passes)
    mean = stack.mean(axis=0)
    var_mean = stack.var(axis=0, ddof=1) / a.passes
    h, w = mean.shape[:2]
    n_tests = h * w * 3
    alpha_px = 1.0 - (1.0 - a.alpha) ** (1.0 / n_tests)
    from scipy.stats import t as student_t

    def z_test(ours, ours_var_mean, ours_dof):
        """Mitsuba's per-pixel test of a render against a reference: the difference of the means
        over its standard error. Both variances are estimated from a few independent passes, so
        the statistic is Student-t distributed with the Welch–Satterthwaite degrees of freedom,
        not normal: with the normal tail, ~1e-3 of the tests would reject by chance at 7 degrees
        of freedom, against the Šidák level of 4e-8."""
        d = ours - mean
        # A floor for the f32 pipelines (Mitsuba's scalar_rgb, EXR buffers, f32 uv in PLY):
        # differences below 1e-3 relative are rounding, not rendering.
        floor = (a.precision_floor * np.abs(mean)) ** 2
        sd = np.sqrt(var_mean + ours_var_mean + floor)
        with np.errstate(divide="ignore", invalid="ignore"):
            z = np.abs(d) / sd
            va, vb = var_mean, ours_var_mean + floor
            dof = (va + vb) ** 2 / (va ** 2 / (a.passes - 1) + vb ** 2 / ours_dof)
        dof = np.where(np.isfinite(dof), np.clip(dof, min(a.passes - 1, ours_dof), None), a.passes - 1)
        # Pixels without variance must match to rounding.
        zero = sd < 1e-12
        exact_ok = np.abs(d) <= 1e-4 * (1.0 + np.abs(mean))
        p = 2.0 * student_t.sf(np.where(zero, 0.0, z), dof)
        fail = np.where(zero, ~exact_ok, p < alpha_px)
        worst = [(int(x), int(y), int(c), float(ours[y, x, c]), float(mean[y, x, c]), float(sd[y, x, c]))
                 for y, x, c in zip(*np.nonzero(fail))][:20]
        return int(fail.sum()), float(np.nanmin(np.where(zero, 1.0, p))), worst, fail.any(axis=2)

    log("colour test")
    ref_rgb = cat_mean
    fwd_rgb = buf[(fwd_dir, "rgb.exr")][:, :, :3]
    ref_fail, ref_pmin, ref_worst, ref_mask = z_test(ref_rgb, cat_var_mean, a.catoptric_runs - 1)
    # The forward renderer samples pixel centres only: it is tested against the same estimate
    # with catoptric's reference variance (its edge pixels are expected to fail).
    fwd_fail, fwd_pmin, _, fwd_mask = z_test(fwd_rgb, cat_var_mean, a.catoptric_runs - 1)
    write_png(os.path.join(out, "mitsuba.png"), mean)
    mi.util.write_bitmap(os.path.join(out, "mitsuba.exr"), mean.astype(np.float32))
    write_png(os.path.join(out, "difference_reference.png"), 4 * np.abs(ref_rgb - mean))
    write_png(os.path.join(out, "difference_forward.png"), 4 * np.abs(fwd_rgb - mean))
    # Where the colour test rejects (red) over the Mitsuba image in grey.
    for file, m in (("colour_failures_reference.png", ref_mask), ("colour_failures_forward.png", fwd_mask)):
        grey = grey_under(mean)
        grey[m] = [1.0, 0.0, 0.0]
        write_png(os.path.join(out, file), grey)

    log("geometry and the lit view")
    # Through every pixel centre of the lit export (the same geometry as the unlit one): the
    # object and point Mitsuba's reflected ray meets, and catoptric's lit model evaluated with
    # Mitsuba's intersections, BSDFs, textures and emitters (scalar loop: works in every variant).
    n = w * h
    on_mirror = np.zeros(n, dtype=bool)
    mi_obj = np.zeros(n, dtype=int)
    p2 = np.full((n, 3), np.nan)
    lit = LitModel(scene_lit, meta_lit)
    mi_lit = np.zeros((n, 3))
    # Per pixel, a bit per light: lit (cosine > 0 and unshadowed); and the smallest |cos θ| of
    # the lit lights, for the terminator (where the facets' flat geometry and the interpolated
    # normals disagree about which side a light is on).
    lit_bits = np.zeros(n, dtype=np.int64)
    # The object each pixel shows, directly or in the mirror (catoptric's object-id buffer).
    mi_seen = np.zeros(n, dtype=int)
    # The ray whose hit was shaded (for the texture-discontinuity test of rejected pixels).
    shaded_ray = {}
    seen_id = lambda sid: int(sid.split("_")[1]) + 1 if sid.startswith("obj_") else 0
    min_cos = np.full(n, np.inf)
    sensor = scene_lit.sensors()[0]
    if not mi.variant().startswith("scalar"):
        raise SystemExit("the per-pixel loop needs a scalar variant")
    for k in range(n):
        x, y = k % w, k // w
        ray, _ = sensor.sample_ray(0.0, 0.5, mi.Point2f((x + 0.5) / w, (y + 0.5) / h), mi.Point2f(0.5, 0.5))
        si = scene_lit.ray_intersect(ray)
        if not bool(si.is_valid()):
            mi_lit[k] = lit.environment(si)
            continue
        if si.shape.id() != "mirror":
            mi_lit[k], lit_bits[k], min_cos[k] = lit.shade(si)
            mi_seen[k] = seen_id(si.shape.id())
            shaded_ray[k] = ray
            continue
        on_mirror[k] = True
        nrm = si.sh_frame.n
        d = ray.d
        refl = d - 2.0 * dr.dot(d, nrm) * nrm
        # Not si.spawn_ray: its offset along the normal (~1e-4 of the scene scale in f32) would
        # shift the reflected ray sideways; moving along the ray itself leaves its line exact.
        p = si.p
        scale = 1.0 + max(abs(float(p[0])), abs(float(p[1])), abs(float(p[2])))
        ray2 = mi.Ray3f(p + refl * (1e-4 * scale), refl)
        si2 = scene_lit.ray_intersect(ray2)
        # A reflected ray that meets the mirror again would need a second bounce, which catoptric
        # does not simulate (it records no object there, as for the environment).
        if bool(si2.is_valid()) and si2.shape.id() != "mirror":
            sid = si2.shape.id()
            mi_obj[k] = int(sid.split("_")[1]) + 1 if sid.startswith("obj_") else -1
            p2[k] = [float(si2.p[0]), float(si2.p[1]), float(si2.p[2])]
        if not lit.reflective(si):
            mi_lit[k] = lit.mirror_back(si)
        elif not bool(si2.is_valid()):
            mi_lit[k] = lit.environment(si2)
        elif si2.shape.id() != "mirror":
            mi_lit[k], lit_bits[k], min_cos[k] = lit.shade(si2)
            mi_seen[k] = seen_id(si2.shape.id())
            shaded_ray[k] = ray2
        # else: a second bounce, black.

    log("comparing buffers")
    cat_ids = buf[(ref_dir, "object_id.exr")]
    cat_obj = cat_ids[:, :, 0].ravel().round().astype(int)
    cat_mirror = cat_ids[:, :, 1].ravel() > 0.5
    cat_src = buf[(ref_dir, "source_point.exr")][:, :, :3].reshape(n, 3)
    fwd_ids = buf[(fwd_dir, "object_id.exr")][:, :, 0].ravel().round().astype(int)
    fwd_src = buf[(fwd_dir, "source_point.exr")][:, :, :3].reshape(n, 3)

    both = on_mirror & cat_mirror
    same = both & (mi_obj == cat_obj)
    seen = same & (cat_obj > 0)
    dist = np.linalg.norm(p2 - cat_src, axis=1)
    fdist = np.linalg.norm(p2 - fwd_src, axis=1)
    tol = a.point_tolerance
    if tol is None:
        tol = 1e-4 if meta.get("mirror_mesh") is None else 2e-2
    # The f32 EXR buffers carry ~7 digits: a floor of 1e-6 relative to the coordinates.
    floor = 1e-6 * (1.0 + np.abs(cat_src).max(axis=1))
    close = seen & (dist <= tol + floor)
    mirror_px = int(both.sum())
    frac_same = float(same.sum()) / max(mirror_px, 1)
    frac_close = float(close.sum() + (same & (cat_obj == 0)).sum()) / max(mirror_px, 1)
    # The forward renderer against Mitsuba over the same mirror pixels (object or nothing), as
    # the reference; its points only where both see an object.
    fwd_agree = both & (fwd_ids == mi_obj)
    fwd_same = fwd_agree & (mi_obj > 0)
    summary = {
        "scene": name,
        "variant": variant,
        "resolution": [w, h],
        "mirror": "analytic sphere" if meta.get("mirror_mesh") is None else f"mesh {meta['mirror_mesh']['segments']} x {meta['mirror_mesh']['rings']} quads, analytic vertex normals",
        "curved_objects_level": meta["curved_object_level"],
        "mirror_pixels": mirror_px,
        "mask_mismatch": int((on_mirror != cat_mirror).sum()),
        "same_object_fraction": frac_same,
        "point_tolerance": tol,
        "same_object_and_point_fraction": frac_close,
        "source_point_error_median": float(np.median(dist[seen])) if seen.any() else 0.0,
        "source_point_error_p99": float(np.quantile(dist[seen], 0.99)) if seen.any() else 0.0,
        "forward_same_object_fraction": float(fwd_agree.sum()) / max(mirror_px, 1),
        "forward_source_point_error_median": float(np.median(fdist[fwd_same])) if fwd_same.any() else 0.0,
        "forward_source_point_error_p95": float(np.quantile(fdist[fwd_same], 0.95)) if fwd_same.any() else 0.0,
        "colour_alpha": a.alpha,
        "colour_precision_floor": a.precision_floor,
        "colour_alpha_per_test_sidak": alpha_px,
        "colour_reference_failing_tests": ref_fail,
        "colour_reference_min_p": ref_pmin,
        "colour_reference_failing_pixels": ref_worst,
        "colour_forward_failing_tests": fwd_fail,
        "colour_forward_min_p": fwd_pmin,
        "mitsuba_spp_total": a.spp * a.passes,
        "mitsuba_render_s": t_mi,
        "mitsuba_s_per_spp": t_mi / (a.spp * a.passes),
        "catoptric_spp_total": a.catoptric_spp * a.catoptric_runs,
        "catoptric_wall_s_per_spp": t_cat_wall / a.catoptric_spp,
        "catoptric_centre_trace_s": cat_timing["timings_s"]["trace"],
    }
    log("lit view")
    summary.update(lit_verdicts(a, out, w, h, mi_lit, lit_rgb, mi_seen, cat_obj, on_mirror, lit_bits, min_cos, meta_lit,
                                lambda k: k in shaded_ray and lit.on_texture_edge(
                                    scene_lit.ray_intersect(shaded_ray[k]), a.lit_tolerance,
                                    0.0 if np.isnan(dist[k]) else 2.0 * float(dist[k]))))
    summary["geometry_pass"] = bool(frac_close >= 0.999)
    summary["colour_pass"] = bool(ref_fail == 0)
    summary["pass"] = summary["geometry_pass"] and summary["colour_pass"] and summary["lit_pass"]
    json.dump(summary, open(os.path.join(out, "summary.json"), "w"), indent=2)
    for k, v in summary.items():
        print(f"{k:40} {v}")
    # Geometry gates the exit code; the colour verdict is reported (its known differences —
    # the resampled environment map, the tessellated mirror's silhouette — are in docs/measurements.md).
    return 0 if summary["pass"] or not a.strict else 1


if __name__ == "__main__":
    sys.exit(main())
