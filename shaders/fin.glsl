// Fins: a quad on every edge, its v = 1 pair extruded along the vertex normals by fur:length;
// faded in near silhouettes and out where the surface faces the viewer.

#include "common.glsl"

#if defined VERTEX_SHADER
uniform mat4 u_view_proj;
uniform mat4 u_model;
uniform float u_fur_length;
uniform vec3 u_eye;
uniform vec2 u_fade;            // |dot(edge normal, view)|: full fin below .x, none above .y
in vec3 in_position;
in vec3 in_normal;              // smooth vertex normal (the extrusion direction)
in vec3 in_edge_normal;         // mean of the two faces' normals (one face on a boundary)
in vec3 in_edge_dir;            // unit, along the edge, the fin's x axis
in vec2 in_fin_uv;              // u: fin-texture units along the edge; v: 0 root, 1 tip
in vec2 in_albedo_st;           // finSt at this end
in vec2 in_dudv;                // finAlbedoDuDv
in float in_stiffness;          // primvars:fur:stiffness at this end (0 where none)
in vec3 in_comb;                // primvars:fur:comb at this end, object space (0 where none)
in float in_length_scale;       // primvars:fur:lengthScale at this end (1 where none)
out vec2 v_uv;
out vec2 v_albedo_st;
out vec2 v_dudv;
out vec3 v_x;
out vec3 v_y;
out vec3 v_world;
out float v_fade;
void main() {
    vec3 n = safe_normalize(mat3(u_model) * in_normal, vec3(0.0, 0.0, 1.0));
    vec4 world = u_model * vec4(in_position, 1.0);
    // the same bend as the shells, so the fin's top edge is the outermost shell's
    vec3 bp = FUR_BEND_AT(n, in_position, in_stiffness, mat3(u_model), in_comb);
#ifdef FUR_LENGTH_SCALE
    float scale = clamp(in_length_scale, 0.0, 1.0);
#else
    float scale = 1.0;
#endif
    world.xyz += fur_offset(n, in_fin_uv.y, u_fur_length * scale, bp);
    vec3 en = safe_normalize(mat3(u_model) * in_edge_normal, n);
    vec3 v = safe_normalize(u_eye - world.xyz, en);
    float s = abs(dot(en, v));
    v_fade = 1.0 - smoothstep(u_fade.x, max(u_fade.y, u_fade.x + 1e-3), s);
    v_uv = in_fin_uv;
    v_albedo_st = in_albedo_st;
    v_dudv = in_dudv;
    v_x = safe_normalize(mat3(u_model) * in_edge_dir, vec3(1.0, 0.0, 0.0));
    v_y = safe_normalize(fur_bend_dir(n, 0.5, bp), n);
    v_world = world.xyz;
    gl_Position = u_view_proj * world;
}
#elif defined FRAGMENT_SHADER
uniform sampler2D u_fin_a;      // dir.x dir.y dir.z opacity
uniform sampler2D u_fin_b;      // src.u thinning coverage (unused)
uniform sampler2D u_albedo;
uniform float u_density;
uniform float u_spec_exp;
uniform vec3 u_eye;
in vec2 v_uv;
in vec2 v_albedo_st;
in vec2 v_dudv;
in vec3 v_x;
in vec3 v_y;
in vec3 v_world;
in float v_fade;
out vec4 f_color;
void main() {
    if (v_fade < 0.004) discard;
    vec4 a = TEXEL_DIR(texture(u_fin_a, v_uv));
#if defined FUR_ALBEDO_MAP || defined FUR_THINNING
    vec4 b = TEXEL_FIN_SRC(texture(u_fin_b, v_uv));
#endif
#ifdef FUR_ALBEDO_MAP
    // colour sourcing for fins: the hair's root is src.u away along the edge
    vec4 alb = texture(u_albedo, v_albedo_st + b.x * v_dudv);
#else
    vec4 alb = u_albedo_value;
#endif
#ifdef FUR_THINNING
    if (b.y > alb.a * u_density || a.w < 0.004) discard;
#else
    if (a.w < 0.004) discard;
#endif
    vec3 y = safe_normalize(v_y, vec3(0.0, 0.0, 1.0));
    vec3 x = safe_normalize(v_x - y * dot(y, v_x), vec3(1.0, 0.0, 0.0));
    vec3 z = cross(x, y);
    vec3 hair = safe_normalize(x * a.x + y * a.y + z * a.z, y);
    vec3 v = safe_normalize(u_eye - v_world, y);
    vec3 c = shade_strand(alb.rgb, hair, v, u_spec_exp, mix(0.35, 1.0, clamp(v_uv.y, 0.0, 1.0)));
    float alpha = clamp(a.w * v_fade, 0.0, 1.0);
    f_color = vec4(c * alpha, alpha);
}
#endif
