// genu 3D viewport: lit triangle meshes (bones, femoral component, tray and insert halves).
// Positions in millimetres; `model` places a rigid group (the tibia's moves with the flexion),
// `view_proj` is the camera. Gouraud shading: each corner carries its smoothed normal (creases
// kept) and its material, lit once per vertex (a software rasterizer pays per pixel) and
// interpolated. Output is display-encoded (gamma 2.2) for an Rgba8Unorm target, its alpha the
// part's opacity.

struct Uniforms {
    view_proj: mat4x4<f32>,
    model: mat4x4<f32>,
    // xyz: towards the key light (above the viewer's shoulder), w: ambient
    light: vec4<f32>,
    // xyz: towards the viewer (the fill light comes from there), w: the fill's strength
    eye: vec4<f32>,
    // x: opacity
    params: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: Uniforms;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    // rgb: the part's colour (display-encoded), a: 1 for metal, 0 for matte
    @location(2) color: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec4<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    let world = u.model * vec4<f32>(v.position, 1.0);
    out.clip = u.view_proj * world;
    let view = normalize(u.eye.xyz);
    var n = normalize((u.model * vec4<f32>(v.normal, 0.0)).xyz);
    // two-sided: the side facing the viewer is lit
    if dot(n, view) < 0.0 {
        n = -n;
    }
    let key = normalize(u.light.xyz);
    let metal = clamp(v.color.a, 0.0, 1.0);
    let base = pow(v.color.rgb, vec3<f32>(2.2));
    let diffuse = 0.8 * max(dot(n, key), 0.0) + u.eye.w * max(dot(n, view), 0.0);
    // Blinn–Phong highlight of the key light: broad and faint on bone and polyethylene,
    // tight and bright, tinted by the colour, on metal
    let h = normalize(key + view);
    let shininess = mix(12.0, 40.0, metal);
    let strength = mix(0.05, 0.8, metal);
    let spec = strength * pow(max(dot(n, h), 0.0), shininess);
    let tint = mix(vec3<f32>(1.0), base, 0.5 * metal);
    // metal also mirrors its surroundings: a sky brighter above (proximal) than the floor
    let r = 2.0 * dot(n, view) * n - view;
    let env = 0.3 + 0.7 * smoothstep(-0.5, 0.8, r.y);
    let ambient = u.light.w;
    let lambert = base * (ambient + (1.0 - ambient) * diffuse);
    let linear = mix(lambert, 0.35 * lambert + 0.6 * env * tint, metal) + spec * tint;
    out.color = vec4<f32>(pow(min(linear, vec3<f32>(1.0)), vec3<f32>(1.0 / 2.2)), u.params.x);
    return out;
}

@fragment
fn fs_main(v: VertexOut) -> @location(0) vec4<f32> {
    return v.color;
}
