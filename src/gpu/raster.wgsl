// The visibility pass on the GPU: triangles given by their vertices' screen positions (pixels,
// y down), view depths and test depths, drawn with the GPU's own rasteriser (pixel-centre
// sampling, top-left fill rule) into a visibility buffer: per pixel the index of the triangle
// drawn and its depth. The test depth is interpolated perspective-correctly — the clip position
// carries w = the view depth — exactly as the CPU rasteriser's d = Σ λ d/z / Σ λ 1/z.

struct Params {
    // The target's size in pixels, the depth normalisation 1/d_max, and whether a mask applies.
    size: vec2<f32>,
    inv_depth: f32,
    masked: u32,
    // The mask's row length (pixels).
    mask_width: u32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
};

struct VIn {
    // Screen x, y (px), view depth, test depth.
    @location(0) screen_depth: vec4<f32>,
    @location(1) tri: u32,
};

struct VOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) depth: f32,
    @location(1) @interpolate(flat) tri: u32,
};

@group(0) @binding(0) var<uniform> prm: Params;
// One u32 per pixel: nonzero where the reflection may be drawn (the mirror's front pixels).
// The mask, one bit a pixel (bit k % 32 of word k / 32 for pixel k = row · mask_width + column).
@group(0) @binding(1) var<storage, read> mask: array<u32>;

@vertex
fn vs(v: VIn) -> VOut {
    var o: VOut;
    let w = max(v.screen_depth.z, 1e-30);
    let ndc = vec2<f32>(2.0 * v.screen_depth.x / prm.size.x - 1.0, 1.0 - 2.0 * v.screen_depth.y / prm.size.y);
    o.clip = vec4<f32>(ndc * w, 0.5 * w, w);
    o.depth = v.screen_depth.w;
    o.tri = v.tri;
    return o;
}

struct FOut {
    @location(0) tri: u32,
    @location(1) depth: f32,
    @builtin(frag_depth) test: f32,
};

@fragment
fn fs(v: VOut) -> FOut {
    if prm.masked != 0u {
        let k = u32(v.clip.y) * prm.mask_width + u32(v.clip.x);
        if ((mask[k >> 5u] >> (k & 31u)) & 1u) == 0u { discard; }
    }
    var o: FOut;
    o.tri = v.tri + 1u;
    o.depth = v.depth;
    o.test = clamp(v.depth * prm.inv_depth, 0.0, 1.0);
    return o;
}
