// Shells: one instanced draw, gl_InstanceID = drawn layer. Each vertex moves along its smooth
// normal by fur:length * (k + 1) / N (the fur length is a uniform: growing fur costs nothing).

#include "common.glsl"

#if defined VERTEX_SHADER
uniform mat4 u_view_proj;
uniform mat4 u_model;
uniform float u_fur_length;
uniform int u_shells;          // layers drawn (LOD may draw fewer than the texture has)
uniform int u_layers;          // layers in the texture
in vec3 in_position;
in vec3 in_normal;
in vec4 in_tangent;            // xyz: T from the fur coordinates' s; w: +1 or -1, B = w * cross(N, T)
in vec2 in_texcoord_0;         // albedo st
in vec2 in_texcoord_1;         // fur coordinates: primvars:fur:st (st on v1 assets)
in vec4 in_st_jacobian;        // d(st)/d(fur:st), columns xy and zw (identity on v1 assets)
in float in_stiffness;         // primvars:fur:stiffness (0 where the asset has none)
in vec3 in_comb;               // primvars:fur:comb, object space (0 where none)
in float in_length_scale;      // primvars:fur:lengthScale (1 where none)
out vec2 v_st;
out vec2 v_fur_st;
out vec4 v_jac;
out vec3 v_t;
out vec3 v_b;
out vec3 v_n;
out vec3 v_world;
flat out float v_layer;
flat out float v_height;
out float v_length_scale;
void main() {
    float h = float(gl_InstanceID + 1) / float(max(u_shells, 1));
    // the texture layer whose height is nearest this shell's
    v_layer = clamp(floor(h * float(u_layers) + 0.5) - 1.0, 0.0, float(u_layers - 1));
    v_height = h;
    vec3 n0 = safe_normalize(mat3(u_model) * in_normal, vec3(0.0, 0.0, 1.0));
    vec3 bp = FUR_BEND_AT(n0, in_position, in_stiffness, mat3(u_model), in_comb);
    // a bent hair's frame follows its arc: N becomes the bend direction at this height
    vec3 n = safe_normalize(fur_bend_dir(n0, h, bp), n0);
    vec3 t = safe_normalize(mat3(u_model) * in_tangent.xyz, vec3(1.0, 0.0, 0.0));
    v_n = n;
    v_t = t;
    v_b = (in_tangent.w < 0.0 ? -1.0 : 1.0) * cross(n, safe_normalize(t - n * dot(n, t), t));
    v_st = in_texcoord_0;
    v_fur_st = in_texcoord_1;
#ifdef FUR_ST_JACOBIAN
    v_jac = in_st_jacobian;
#else
    v_jac = vec4(1.0, 0.0, 0.0, 1.0);
#endif
    vec4 world = u_model * vec4(in_position, 1.0);
#ifdef FUR_LENGTH_SCALE
    float scale = clamp(in_length_scale, 0.0, 1.0);
#else
    float scale = 1.0;
#endif
    v_length_scale = scale;
    world.xyz += fur_offset(n0, h, u_fur_length * scale, bp);
    v_world = world.xyz;
    gl_Position = u_view_proj * world;
}
#elif defined FRAGMENT_SHADER
uniform sampler2DArray u_shell_a;   // dir.x dir.y dir.z opacity
uniform sampler2DArray u_shell_b;   // src.s src.t thinning coverage
uniform sampler2D u_albedo;         // rgb scene-linear, a = density
uniform float u_tiling;             // tiles per unit of the fur coordinates
uniform float u_density;
uniform float u_spec_exp;
uniform vec3 u_eye;                 // camera position, same space as v_world
uniform float u_slab;               // 2 h / (pi r): slab height over hair radius (0: off)
uniform int u_shells;               // shells drawn
in vec2 v_st;
in vec2 v_fur_st;
in vec4 v_jac;
in vec3 v_t;
in vec3 v_b;
in vec3 v_n;
in vec3 v_world;
flat in float v_layer;
flat in float v_height;
in float v_length_scale;
out vec4 f_color;
void main() {
#ifdef FUR_LENGTH_SCALE
    if (v_length_scale <= 1e-3) discard;            // bald where the length map says so
#endif
    vec3 tile = vec3(v_fur_st * u_tiling, v_layer);
    vec4 a = TEXEL_DIR(texture(u_shell_a, tile));
#if defined FUR_ALBEDO_MAP || defined FUR_THINNING
    vec4 b = TEXEL_SHELL_SRC(texture(u_shell_b, tile));
#endif
#ifdef FUR_ALBEDO_MAP
    // colour sourcing: every hair takes its root's albedo over its whole length; the root is
    // src away in the fur's coordinates, mapped into the albedo's by their Jacobian
    vec4 alb = texture(u_albedo, v_st + mat2(v_jac.xy, v_jac.zw) * (b.xy / max(u_tiling, 1e-6)));
#else
    vec4 alb = u_albedo_value;
#endif
#ifdef FUR_THINNING
    float density = alb.a * u_density;
    if (b.z > density || a.w < 0.004) discard;
#else
    if (a.w < 0.004) discard;
#endif
    vec3 n = safe_normalize(v_n, vec3(0.0, 0.0, 1.0));
    vec3 t = safe_normalize(v_t - n * dot(n, v_t), vec3(1.0, 0.0, 0.0));
    vec3 bb = safe_normalize(v_b, cross(n, t));
    vec3 hair = safe_normalize(t * a.x + bb * a.y + n * a.z, n);
    vec3 v = safe_normalize(u_eye - v_world, n);
    float occlusion = mix(0.35, 1.0, v_height);      // deep in the fur is darker
    vec3 c = shade_strand(alb.rgb, hair, v, u_spec_exp, occlusion);
    // Coverage: the texture holds each hair's cross-section in this slice, but the shell
    // stands for a slab of height h = fur length / N. Seen along v, a hair piece of that slab
    // (unit tangent t) covers 2 r h |t x v| / |t.n| of its side, and its cross-section only
    // once for all N shells (they stack on the same hair). Over the shell's own projected
    // area that is k = (u_slab |t x v| / |t.n| + |t.v| / N) / |n.v| cross-sections, with
    // u_slab = 2 h / (pi r); optical depth scales by k (Beer-Lambert: 1 - (1 - a)^k). Both
    // cosines are capped near grazing, where fins take over. u_slab = 0: the texture as is.
    float ct = abs(dot(n, v));
    float tv = abs(dot(hair, v));
    float slab = u_slab * v_length_scale;           // the slab is as tall as the local fur
    float k = slab > 0.0
        ? (slab * safe_sqrt(1.0 - tv * tv) / max(abs(dot(hair, n)), 0.2) + tv / float(max(u_shells, 1)))
          / max(ct, 0.2)
        : 1.0;
    float alpha = 1.0 - pow(clamp(1.0 - a.w, 0.0, 1.0), k);
    f_color = vec4(c * alpha, alpha);               // premultiplied
}
#endif
