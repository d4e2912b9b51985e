// The bald skin under the fur: opaque, albedo-coloured, Lambert-lit, depth written.

#include "common.glsl"

#if defined VERTEX_SHADER
uniform mat4 u_view_proj;
uniform mat4 u_model;          // rotation and scale; translation relative to the camera
in vec3 in_position;
in vec3 in_normal;
in vec2 in_texcoord_0;
out vec3 v_normal;
out vec2 v_st;
void main() {
    v_normal = mat3(u_model) * in_normal;
    v_st = in_texcoord_0;
    gl_Position = u_view_proj * (u_model * vec4(in_position, 1.0));
}
#elif defined FRAGMENT_SHADER
uniform sampler2D u_albedo;
uniform float u_skin_darken;    // the skin is seen through the fur's roots: darker than the hair
in vec3 v_normal;
in vec2 v_st;
out vec4 f_color;
void main() {
    vec3 n = safe_normalize(v_normal, vec3(0.0, 0.0, 1.0));
#ifdef FUR_ALBEDO_MAP
    vec3 a = texture(u_albedo, v_st).rgb * u_skin_darken;
#else
    vec3 a = u_albedo_value.rgb * u_skin_darken;
#endif
    float k = max(dot(n, u_key_dir), 0.0);
    float f = max(dot(n, u_fill_dir), 0.0);
    f_color = vec4(a * (u_ambient + u_key_color * k + u_fill_color * f), 1.0);
}
#endif
