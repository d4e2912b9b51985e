#version 330 core
// Reference strands: camera-facing ribbons of the asset's real hairs, opaque, with the shells'
// lighting, albedo (fetched at the hair's root) and density test.

#include "common.glsl"

#if defined VERTEX_SHADER
uniform mat4 u_view_proj;
uniform mat4 u_model;
uniform vec3 u_eye;
uniform float u_min_width;      // world units: at least this wide so a hair never vanishes
in vec3 in_position;
in vec3 in_tangent;
in float in_side;               // -1 or +1: which edge of the ribbon
in float in_width;              // hair radius at this point, world units
in vec2 in_albedo_st;
in float in_thinning;
in float in_height;             // 0 root .. 1 at fur:length (the shells' occlusion term)
out vec3 v_tangent;
out vec3 v_world;
out vec2 v_albedo_st;
out float v_thinning;
out float v_height;
void main() {
    vec4 world = u_model * vec4(in_position, 1.0);
    vec3 t = safe_normalize(mat3(u_model) * in_tangent, vec3(0.0, 0.0, 1.0));
    vec3 v = safe_normalize(u_eye - world.xyz, vec3(0.0, 0.0, 1.0));
    vec3 side = safe_normalize(cross(t, v), vec3(1.0, 0.0, 0.0));
    world.xyz += side * in_side * max(in_width, u_min_width);
    v_tangent = t;
    v_world = world.xyz;
    v_albedo_st = in_albedo_st;
    v_thinning = in_thinning;
    v_height = in_height;
    gl_Position = u_view_proj * world;
}
#elif defined FRAGMENT_SHADER
uniform sampler2D u_albedo;
uniform float u_density;
uniform float u_spec_exp;
uniform vec3 u_eye;
in vec3 v_tangent;
in vec3 v_world;
in vec2 v_albedo_st;
in float v_thinning;
in float v_height;
out vec4 f_color;
void main() {
    vec4 alb = texture(u_albedo, v_albedo_st);
    if (v_thinning > alb.a * u_density) discard;
    vec3 t = safe_normalize(v_tangent, vec3(0.0, 0.0, 1.0));
    vec3 v = safe_normalize(u_eye - v_world, t);
    f_color = vec4(shade_strand(alb.rgb, t, v, u_spec_exp, mix(0.35, 1.0, clamp(v_height, 0.0, 1.0))), 1.0);
}
#endif
