// The bald skin under the fur: opaque, albedo-coloured, Lambert-lit, depth written. Where the
// fur is too short on screen to draw (LOD), the skin takes the fur's mean look instead.

#include "common.glsl"

#if defined VERTEX_SHADER
uniform mat4 u_view_proj;
uniform mat4 u_model;          // rotation and scale; translation relative to the camera
uniform float u_skin_lift;     // world: 0, or (fur under a pixel) the fur's mean height, pushed along the normal
in vec3 in_position;
in vec3 in_normal;
in vec2 in_texcoord_0;
out vec3 v_normal;
out vec2 v_st;
out vec3 v_world;              // relative to the camera
void main() {
    v_normal = mat3(u_model) * in_normal;
    v_st = in_texcoord_0;
    vec4 world = u_model * vec4(in_position, 1.0);
    world.xyz += safe_normalize(v_normal, vec3(0.0)) * u_skin_lift;
    v_world = world.xyz;
    gl_Position = u_view_proj * world;
}
#elif defined FRAGMENT_SHADER
uniform sampler2D u_albedo;
uniform float u_skin_darken;    // the skin is seen through the fur's roots: darker than the hair
uniform float u_fur_look;       // 0: the skin; c > 0 (sub-pixel fur): hair along the normal covering c of it
uniform float u_spec_exp;
in vec3 v_normal;
in vec2 v_st;
in vec3 v_world;
out vec4 f_color;
void main() {
    vec3 n = safe_normalize(v_normal, vec3(0.0, 0.0, 1.0));
#ifdef FUR_ALBEDO_MAP
    vec3 alb = texture(u_albedo, v_st).rgb;
#else
    vec3 alb = u_albedo_value.rgb;
#endif
    vec3 a = alb * u_skin_darken;
    float k = max(dot(n, u_key_dir), 0.0);
    float f = max(dot(n, u_fill_dir), 0.0);
    vec3 skin = a * (u_ambient + u_key_color * k + u_fill_color * f);
    if (u_fur_look > 0.0) {
        // the shells' shading of a hair along the normal, at the fur's mean occlusion
        vec3 v = safe_normalize(-v_world, n);
        skin = mix(skin, shade_strand(alb, n, v, u_spec_exp, mix(0.35, 1.0, 0.5)), clamp(u_fur_look, 0.0, 1.0));
    }
    f_color = vec4(skin, 1.0);
}
#endif
