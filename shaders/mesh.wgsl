// genu 3D viewport: lit triangle meshes (bones, femoral component, tray, insert halves).
// Positions in millimetres; `model` places a rigid group (the tibia's moves with the flexion),
// `view_proj` is the camera. Output is display-encoded (gamma 2.2) for an Rgba8Unorm target.

struct Uniforms {
    view_proj: mat4x4<f32>,
    model: mat4x4<f32>,
    // xyz: direction towards the light (view space follows the camera), w: ambient
    light: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: Uniforms;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec3<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    // the face's lit colour: every vertex of a face carries the face's normal and colour, so
    // lighting it once per vertex instead of per fragment gives the same colour (a software
    // rasterizer pays the normalize and pow per pixel)
    @location(0) @interpolate(flat) color: vec4<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    let world = u.model * vec4<f32>(v.position, 1.0);
    out.clip = u.view_proj * world;
    let n = normalize((u.model * vec4<f32>(v.normal, 0.0)).xyz);
    // two-sided Lambert with an ambient floor
    let diffuse = abs(dot(n, normalize(u.light.xyz)));
    let linear = v.color * (u.light.w + (1.0 - u.light.w) * diffuse);
    out.color = vec4<f32>(pow(linear, vec3<f32>(1.0 / 2.2)), 1.0);
    return out;
}

@fragment
fn fs_main(v: VertexOut) -> @location(0) vec4<f32> {
    return v.color;
}
