// Reflection points on the GPU: the convex face (σ = +1) of a quadric
// x² + y² + A z² + B z − C = 0 seen from outside, in the mirror's own frame (axis = z).
// The method is the CPU fast path's (src/reflect/fast.rs), in f32:
//   1. the segment test: the segment c–P enters the convex body ⇔ no reflection point (behind);
//   2. the Gauss-map seed: the surface point whose normal bisects the directions of c and P seen
//      from an interior point (centre or focus), and P's foot point when P is close;
//   3. Gauss–Newton on the reflected-ray residual ε(R) = û_P − r̂, r̂ = 2 (n̂·û_c) n̂ − û_c, in the
//      tangent plane, with the analytic Jacobian, backtracking and a retraction onto the surface;
//   4. validation: the law residual, both sides on the reflective face, the mirror's sheet, the
//      mirror's extent (else the extended sheet past the rim, else nothing).
// Refined mode then takes REFINE_STEPS Newton steps whose residual, update and retraction run in
// double-f32 (a value is hi + lo, |lo| ≤ ulp(hi)/2: 48 bits; Dekker/Knuth error-free
// transformations, fma for the exact product) with the f32 Jacobian: mixed-precision iterative
// refinement, each step multiplying the error by about the f32 Jacobian's relative error.

struct Params {
    // A, B, C (hi) and σ.
    q_hi: vec4<f32>,
    // A, B, C (lo), and the mirror's scale.
    q_lo: vec4<f32>,
    // The camera centre c (hi, lo), mirror frame.
    eye_hi: vec4<f32>,
    eye_lo: vec4<f32>,
    // The mirror's extent: z_min, z_max, squared aperture (< 0: none), law tolerance (rad).
    extent: vec4<f32>,
    // The extended sheet's z range past the rim, the interior point's z, the sheet's side
    // (±1 for a two-sheet hyperboloid, 0 otherwise).
    sheet: vec4<f32>,
    // The two-sheet hyperboloid's centre z₀; 1.0 (see `two_sum`); two unused lanes.
    sheet2: vec4<f32>,
    // count, refine steps, 0, 0
    misc: vec4<u32>,
};

struct Point {
    hi: vec4<f32>,
    lo: vec4<f32>,
};

@group(0) @binding(0) var<uniform> prm: Params;
@group(0) @binding(1) var<storage, read> points: array<Point>;
@group(0) @binding(2) var<storage, read_write> results: array<Point>;

// Status codes (results[i].hi.w, as a float): see `GpuStatus` in project.rs.
const VISIBLE: f32 = 0.0;
const BEYOND: f32 = 1.0;
const BEHIND: f32 = 2.0;
const OUTSIDE: f32 = 3.0;
// Unsettled, by cause.
const INSIDE_BODY: f32 = 4.0;
const NO_SEED: f32 = 5.0;
const NOT_CONVERGED: f32 = 6.0;
const WRONG_FACE: f32 = 7.0;

const F32_EPS: f32 = 1.1920929e-7;

fn qa() -> f32 { return prm.q_hi.x; }
fn qb() -> f32 { return prm.q_hi.y; }
fn qc() -> f32 { return prm.q_hi.z; }

fn value(p: vec3<f32>) -> f32 {
    return p.x * p.x + p.y * p.y + (qa() * p.z + qb()) * p.z - qc();
}

// n = ½ ∇F.
fn normal(p: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(p.x, p.y, qa() * p.z + 0.5 * qb());
}

// x + s n(x) with the root s of F(x + s n) = 0 of smallest magnitude (stable quadratic).
fn retract(x: vec3<f32>) -> vec3<f32> {
    let n = normal(x);
    let a2 = n.x * n.x + n.y * n.y + qa() * n.z * n.z;
    let b2 = x.x * n.x + x.y * n.y + qa() * x.z * n.z + 0.5 * qb() * n.z;
    let c2 = value(x);
    if abs(a2) <= 8.0 * F32_EPS * dot(n, n) {
        if b2 == 0.0 { return x; }
        return x + n * (-c2 / (2.0 * b2));
    }
    let disc = b2 * b2 - a2 * c2;
    if disc < 0.0 { return x; }
    let q = -(b2 + select(-sqrt(disc), sqrt(disc), b2 >= 0.0));
    if q == 0.0 { return x; }
    let t1 = q / a2;
    let t2 = c2 / q;
    return x + n * select(t2, t1, abs(t1) < abs(t2));
}

fn reflected(r: vec3<f32>, eye: vec3<f32>) -> vec3<f32> {
    let n = normalize(normal(r));
    let uc = normalize(eye - r);
    return n * (2.0 * dot(n, uc)) - uc;
}

fn eps(r: vec3<f32>, eye: vec3<f32>, p: vec3<f32>) -> vec3<f32> {
    return normalize(p - r) - reflected(r, eye);
}

fn angle_between(a: vec3<f32>, b: vec3<f32>) -> f32 {
    return atan2(length(cross(a, b)), dot(a, b));
}

// The tangent basis and the derivative of ε along tangent v (docs/math.md; problem.rs d_eps).
struct Lin {
    nh: vec3<f32>,
    nl: f32,
    uc: vec3<f32>,
    lc: f32,
    up: vec3<f32>,
    lp: f32,
    mu: f32,
    t1: vec3<f32>,
    t2: vec3<f32>,
};

fn any_orthonormal(n: vec3<f32>) -> vec3<f32> {
    // Duff et al.'s branchless basis.
    let s = select(-1.0, 1.0, n.z >= 0.0);
    let a = -1.0 / (s + n.z);
    let b = n.x * n.y * a;
    return vec3<f32>(1.0 + s * n.x * n.x * a, s * b, -s * n.x);
}

fn linearize(r: vec3<f32>, eye: vec3<f32>, p: vec3<f32>) -> Lin {
    var l: Lin;
    let n = normal(r);
    l.nl = length(n);
    l.nh = n / l.nl;
    let c = eye - r;
    l.lc = length(c);
    l.uc = c / l.lc;
    let u = p - r;
    l.lp = length(u);
    l.up = u / l.lp;
    l.mu = dot(l.nh, l.uc);
    l.t1 = any_orthonormal(l.nh);
    l.t2 = cross(l.nh, l.t1);
    return l;
}

fn d_eps(l: Lin, v: vec3<f32>) -> vec3<f32> {
    let duc = (v - l.uc * dot(l.uc, v)) * (-1.0 / l.lc);
    let dup = (v - l.up * dot(l.up, v)) * (-1.0 / l.lp);
    let dn = vec3<f32>(v.x, v.y, qa() * v.z);
    let dnh = (dn - l.nh * dot(l.nh, dn)) / l.nl;
    let dmu = dot(dnh, l.uc) + dot(l.nh, duc);
    let dr = l.nh * (2.0 * dmu) + dnh * (2.0 * l.mu) - duc;
    return dup - dr;
}

// The Gauss–Newton step (tangent plane) at r for residual e.
fn gn_step(l: Lin, e: vec3<f32>) -> vec3<f32> {
    let j1 = d_eps(l, l.t1);
    let j2 = d_eps(l, l.t2);
    let a11 = dot(j1, j1);
    let a12 = dot(j1, j2);
    let a22 = dot(j2, j2);
    let b1 = -dot(j1, e);
    let b2 = -dot(j2, e);
    let det = a11 * a22 - a12 * a12;
    if !(abs(det) > 0.0) { return vec3<f32>(0.0); }
    let d1 = (b1 * a22 - b2 * a12) / det;
    let d2 = (a11 * b2 - a12 * b1) / det;
    return l.t1 * d1 + l.t2 * d2;
}

struct Polished {
    r: vec3<f32>,
    norm: f32,
    iters: u32,
};

// On the mirror's sheet (always, but for a two-sheet hyperboloid).
fn on_sheet(x: vec3<f32>) -> bool {
    let side = prm.sheet.w;
    return side == 0.0 || (x.z - prm.sheet2.x) * side > 0.0;
}

// Gauss–Newton from `start` (retracted); a start or step that lands on the other sheet of a
// two-sheet hyperboloid is refused (norm 1e30 for a start).
fn polish(start: vec3<f32>, eye: vec3<f32>, p: vec3<f32>) -> Polished {
    var r = retract(start);
    if !on_sheet(r) { return Polished(r, 1e30, 0u); }
    var e = eps(r, eye, p);
    var norm = length(e);
    let scale = prm.q_lo.w;
    let step_tol = 4.0 * F32_EPS * (scale + max(abs(r.x), max(abs(r.y), abs(r.z))));
    var it = 0u;
    loop {
        if it >= 60u || !(norm > F32_EPS) { break; }
        it += 1u;
        var step = gn_step(linearize(r, eye, p), e);
        let sl = length(step);
        if sl > 0.5 * scale { step = step * (0.5 * scale / sl); }
        var accepted = false;
        for (var k = 0; k < 12; k++) {
            let cand = retract(r + step);
            let e2 = eps(cand, eye, p);
            let n2 = length(e2);
            if on_sheet(cand) && (n2 <= norm || n2 <= 4.0 * F32_EPS) {
                r = cand;
                e = e2;
                norm = n2;
                accepted = true;
                break;
            }
            step = step * 0.5;
        }
        if !accepted || length(step) <= step_tol { break; }
    }
    return Polished(r, norm, it);
}

// The surface point whose outward normal is the unit vector n (fast.rs gauss_map_point).
fn gauss_map_point(n: vec3<f32>) -> vec4<f32> {
    let h = 0.5;
    let hn = n.x * n.x + n.y * n.y;
    var lam: f32;
    if qa() == 0.0 {
        if n.z == 0.0 { return vec4<f32>(0.0, 0.0, 0.0, -1.0); }
        lam = h * qb() / n.z;
    } else {
        let k = qc() + qb() * qb() / (4.0 * qa());
        let l2 = k * qa() / (qa() * hn + n.z * n.z);
        if !(l2 > 0.0) { return vec4<f32>(0.0, 0.0, 0.0, -1.0); }
        lam = sqrt(l2);
    }
    if !(lam > 0.0) { return vec4<f32>(0.0, 0.0, 0.0, -1.0); }
    let x = lam * n.x;
    let y = lam * n.y;
    var z: f32;
    if qa() == 0.0 { z = (qc() - x * x - y * y) / qb(); } else { z = (lam * n.z - h * qb()) / qa(); }
    return vec4<f32>(x, y, z, 1.0);
}

// Inside (or on) the convex body K the mirror's sheet bounds: F ≤ 0 on the sheet's side of a
// two-sheet hyperboloid's centre (the other sheet's bowl, F < 0 too, is outside K).
fn inside_body(x: vec3<f32>) -> bool {
    let side = prm.sheet.w;
    return !(value(x) > 0.0) && (side == 0.0 || (x.z - prm.sheet2.x) * side > 0.0);
}

// The segment c–P enters the convex body K (validate.rs segment_enters_body, P a point).
fn segment_enters_body(c: vec3<f32>, p: vec3<f32>) -> bool {
    if inside_body(p) { return false; }
    let d = p - c;
    let a2 = d.x * d.x + d.y * d.y + qa() * d.z * d.z;
    let b2 = c.x * d.x + c.y * d.y + qa() * c.z * d.z + 0.5 * qb() * d.z;
    let c2 = value(c);
    if !(a2 > 0.0 && -b2 > 0.0 && b2 * b2 > a2 * c2) { return false; }
    let t_min = -b2 / a2;
    if !(t_min < 1.0) { return false; }
    let x = c + d * t_min;
    let depth = -(c2 - b2 * b2 / a2) / (2.0 * length(normal(x)));
    let side = prm.sheet.w;
    let on_sheet = side == 0.0 || (x.z - prm.sheet2.x) * side > 0.0;
    return on_sheet && depth > 1e-6 * prm.q_lo.w;
}

// ---- double-f32 ------------------------------------------------------------------------------
// A value is vec2(hi, lo). The error-free transformations need IEEE rounding of each operation
// and no reassociation; `one` (a uniform the compiler cannot fold) keeps optimisers from
// simplifying (a + b) − a to b.

fn two_sum(a: f32, b: f32) -> vec2<f32> {
    let s = a + b;
    let bb = s * prm.sheet2.y - a;
    let e = (a - (s - bb)) + (b - bb);
    return vec2<f32>(s, e);
}

fn quick_two_sum(a: f32, b: f32) -> vec2<f32> {
    let s = a + b;
    let e = b - (s * prm.sheet2.y - a);
    return vec2<f32>(s, e);
}

// Veltkamp's split: a = hi + lo with 12-bit halves, so that products of halves are exact.
fn split_f(a: f32) -> vec2<f32> {
    let c = (4097.0 * a) * prm.sheet2.y;
    let hi = c - (c - a);
    return vec2<f32>(hi, a - hi);
}

// Dekker's exact product. (Not WGSL's `fma`: the spec lets it round the product, and lavapipe
// does.)
fn two_prod(a: f32, b: f32) -> vec2<f32> {
    let p = a * b;
    let x = split_f(a);
    let y = split_f(b);
    let e = ((x.x * y.x - p) + x.x * y.y + x.y * y.x) + x.y * y.y;
    return vec2<f32>(p, e);
}

fn dd_add(a: vec2<f32>, b: vec2<f32>) -> vec2<f32> {
    let s = two_sum(a.x, b.x);
    let t = two_sum(a.y, b.y);
    let u = quick_two_sum(s.x, s.y + t.x);
    return quick_two_sum(u.x, u.y + t.y);
}

fn dd_neg(a: vec2<f32>) -> vec2<f32> { return -a; }

fn dd_sub(a: vec2<f32>, b: vec2<f32>) -> vec2<f32> { return dd_add(a, -b); }

fn dd_mul(a: vec2<f32>, b: vec2<f32>) -> vec2<f32> {
    let p = two_prod(a.x, b.x);
    return quick_two_sum(p.x, p.y + (a.x * b.y + a.y * b.x));
}

fn dd_mul_f(a: vec2<f32>, b: f32) -> vec2<f32> {
    let p = two_prod(a.x, b);
    return quick_two_sum(p.x, p.y + a.y * b);
}

fn dd_div(a: vec2<f32>, b: vec2<f32>) -> vec2<f32> {
    let q1 = a.x / b.x;
    let r1 = dd_sub(a, dd_mul_f(b, q1));
    let q2 = r1.x / b.x;
    let r2 = dd_sub(r1, dd_mul_f(b, q2));
    let q3 = r2.x / b.x;
    return dd_add(quick_two_sum(q1, q2), vec2<f32>(q3, 0.0));
}

fn dd_sqrt(a: vec2<f32>) -> vec2<f32> {
    if !(a.x > 0.0) { return vec2<f32>(0.0); }
    let s = sqrt(a.x);
    let r = dd_sub(a, two_prod(s, s));
    return quick_two_sum(s, r.x / (2.0 * s));
}

struct D3 {
    x: vec2<f32>,
    y: vec2<f32>,
    z: vec2<f32>,
};

fn d3(hi: vec3<f32>, lo: vec3<f32>) -> D3 {
    return D3(vec2<f32>(hi.x, lo.x), vec2<f32>(hi.y, lo.y), vec2<f32>(hi.z, lo.z));
}
fn d3_hi(a: D3) -> vec3<f32> { return vec3<f32>(a.x.x, a.y.x, a.z.x); }
fn d3_lo(a: D3) -> vec3<f32> { return vec3<f32>(a.x.y, a.y.y, a.z.y); }
fn d3_sub(a: D3, b: D3) -> D3 { return D3(dd_sub(a.x, b.x), dd_sub(a.y, b.y), dd_sub(a.z, b.z)); }
fn d3_add(a: D3, b: D3) -> D3 { return D3(dd_add(a.x, b.x), dd_add(a.y, b.y), dd_add(a.z, b.z)); }
fn d3_add_f(a: D3, v: vec3<f32>) -> D3 {
    return D3(dd_add(a.x, vec2<f32>(v.x, 0.0)), dd_add(a.y, vec2<f32>(v.y, 0.0)), dd_add(a.z, vec2<f32>(v.z, 0.0)));
}
fn d3_scale(a: D3, s: vec2<f32>) -> D3 { return D3(dd_mul(a.x, s), dd_mul(a.y, s), dd_mul(a.z, s)); }
fn d3_dot(a: D3, b: D3) -> vec2<f32> {
    return dd_add(dd_add(dd_mul(a.x, b.x), dd_mul(a.y, b.y)), dd_mul(a.z, b.z));
}
fn d3_normalize(a: D3) -> D3 {
    let l = dd_sqrt(d3_dot(a, a));
    return D3(dd_div(a.x, l), dd_div(a.y, l), dd_div(a.z, l));
}

fn dq_a() -> vec2<f32> { return vec2<f32>(prm.q_hi.x, prm.q_lo.x); }
fn dq_b() -> vec2<f32> { return vec2<f32>(prm.q_hi.y, prm.q_lo.y); }
fn dq_c() -> vec2<f32> { return vec2<f32>(prm.q_hi.z, prm.q_lo.z); }

fn dd_value(p: D3) -> vec2<f32> {
    let axy = dd_add(dd_mul(p.x, p.x), dd_mul(p.y, p.y));
    let az = dd_mul(dd_add(dd_mul(dq_a(), p.z), dq_b()), p.z);
    return dd_sub(dd_add(axy, az), dq_c());
}

fn dd_normal(p: D3) -> D3 {
    return D3(p.x, p.y, dd_add(dd_mul(dq_a(), p.z), dd_mul_f(dq_b(), 0.5)));
}

// ε = û_P − r̂ in double-f32.
fn dd_eps(r: D3, eye: D3, p: D3) -> vec3<f32> {
    let nh = d3_normalize(dd_normal(r));
    let uc = d3_normalize(d3_sub(eye, r));
    let up = d3_normalize(d3_sub(p, r));
    let mu2 = dd_mul_f(d3_dot(nh, uc), 2.0);
    let rh = d3_sub(d3_scale(nh, mu2), uc);
    let e = d3_sub(up, rh);
    // ε is small at the solution: its hi parts carry it to f32 relative accuracy.
    return d3_hi(e);
}

// One Newton step on F along the normal: s = −F(R) / (2 |n|²).
fn dd_retract(r: D3) -> D3 {
    let f = dd_value(r);
    let n = normal(d3_hi(r));
    return d3_add_f(r, n * (-f.x / (2.0 * dot(n, n))));
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= prm.misc.x { return; }
    let eye = prm.eye_hi.xyz + prm.eye_lo.xyz;
    let pin = points[i];
    let p = pin.hi.xyz + pin.lo.xyz;
    var out: Point;
    if prm.misc.z == 1u {
        let x = vec2<f32>(pin.hi.x, pin.lo.x);
        let y = vec2<f32>(pin.hi.y, pin.lo.y);
        let s = dd_add(x, y);
        let m = dd_mul(x, y);
        let q = dd_div(x, y);
        let r = dd_sqrt(dd_mul(x, x));
        results[i] = Point(vec4<f32>(s, m), vec4<f32>(q, r));
        return;
    }
    out.hi = vec4<f32>(0.0, 0.0, 0.0, OUTSIDE);
    out.lo = vec4<f32>(0.0);
    // P inside the body K: the convex face's reflected rays never enter K, so no reflection
    // point (the sphere path's rule, fast.rs); within 1e-6 of the mirror's size of its surface
    // (distance ≈ F / |∇F|), the CPU decides.
    if inside_body(p) {
        let depth = -value(p) / (2.0 * length(normal(p)));
        out.hi.w = select(INSIDE_BODY, BEHIND, depth > 1e-6 * prm.q_lo.w);
        results[i] = out;
        return;
    }
    if segment_enters_body(eye, p) {
        out.hi.w = BEHIND;
        results[i] = out;
        return;
    }
    // Seeds, best polished answer kept: the Gauss-map point of the bisector, P's foot point,
    // and the foot point of the middle of c's and P's (where the bisector is not a normal of
    // the sheet: a paraboloid's or hyperboloid's normals fill only part of the sphere).
    let o = vec3<f32>(0.0, 0.0, prm.sheet.z);
    let nb = normalize(normalize(eye - o) + normalize(p - o));
    let seed = gauss_map_point(nb);
    var pol = Polished(p, 1e30, 0u);
    if seed.w > 0.0 { pol = polish(seed.xyz, eye, p); }
    if pol.norm > 1e-3 {
        let foot = retract(p);
        let alt = polish(foot, eye, p);
        if alt.norm < pol.norm { pol = alt; }
        if pol.norm > 1e-3 {
            let alt2 = polish(0.5 * (foot + retract(eye)), eye, p);
            if alt2.norm < pol.norm { pol = alt2; }
        }
        if pol.norm > 1e-3 {
            // On the mirror's sheet whatever the others did: its mid-height circle, at the
            // bisector's azimuth.
            let zm = 0.5 * (prm.extent.x + prm.extent.y);
            let rho = sqrt(max(qc() - (qa() * zm + qb()) * zm, 0.0));
            let az = select(vec2<f32>(1.0, 0.0), normalize(nb.xy), length(nb.xy) > 1e-12);
            let alt3 = polish(vec3<f32>(rho * az, zm), eye, p);
            if alt3.norm < pol.norm { pol = alt3; }
        }
    }
    var r = pol.r;
    var iters = pol.iters;
    let residual = angle_between(normalize(p - r), reflected(r, eye));
    let lc = length(eye - r);
    let lp = length(p - r);
    let tol = prm.extent.w + 256.0 * F32_EPS
        * (max(abs(eye.x), max(abs(eye.y), abs(eye.z))) + prm.q_lo.w + max(abs(r.x), max(abs(r.y), abs(r.z))))
        / min(lc, lp);
    let n = normal(r);
    let face_ok = dot(n, eye - r) > 0.0 && dot(n, p - r) > 0.0;
    if !(residual <= tol) || !on_sheet(r) || !all(r == r) {
        out.hi.w = select(NOT_CONVERGED, NO_SEED, pol.iters == 0u && pol.norm > 1e29);
        results[i] = out;
        return;
    }
    if !face_ok {
        // The unique root on the wrong side of the horizon: the CPU's general rules decide
        // (grazing), as the fast path does for non-spheres.
        out.hi.w = WRONG_FACE;
        results[i] = out;
        return;
    }
    var rd = d3(r, vec3<f32>(0.0));
    let steps = prm.misc.y;
    if steps > 0u {
        let eyed = d3(prm.eye_hi.xyz, prm.eye_lo.xyz);
        let pd = d3(pin.hi.xyz, pin.lo.xyz);
        for (var k = 0u; k < steps; k++) {
            let e = dd_eps(rd, eyed, pd);
            let step = gn_step(linearize(d3_hi(rd), eye, p), e);
            rd = dd_retract(d3_add_f(rd, step));
            iters += 1u;
        }
    }
    r = d3_hi(rd);
    let ap = prm.extent.z;
    let in_aperture = ap < 0.0 || r.x * r.x + r.y * r.y <= ap;
    var status = OUTSIDE;
    if r.z >= prm.extent.x && r.z <= prm.extent.y && in_aperture {
        status = VISIBLE;
    } else if r.z >= prm.sheet.x && r.z <= prm.sheet.y {
        status = BEYOND;
    }
    out.hi = vec4<f32>(r, status);
    out.lo = vec4<f32>(d3_lo(rd), bitcast<f32>(iters));
    results[i] = out;
}
