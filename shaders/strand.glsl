// Reference strands: camera-facing ribbons of the asset's real hairs, with the shells' lighting,
// albedo (fetched at the hair's root) and density test. A hair thinner than u_min_width is
// drawn that wide but covers only its true share of it: stochastic transparency (Enderton et
// al. 2010), a seeded hash per fragment and strand, averaged by supersampling. Depth-tested and
// opaque where kept, so no sorting is needed and coverage stays right in expectation.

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
out float v_coverage;
void main() {
    vec4 world = u_model * vec4(in_position, 1.0);
    vec3 t = safe_normalize(mat3(u_model) * in_tangent, vec3(0.0, 0.0, 1.0));
    vec3 v = safe_normalize(u_eye - world.xyz, vec3(0.0, 0.0, 1.0));
    vec3 side = safe_normalize(cross(t, v), vec3(1.0, 0.0, 0.0));
    float drawn = max(in_width, u_min_width);
    world.xyz += side * in_side * drawn;
    v_coverage = clamp(in_width / max(drawn, 1e-30), 0.0, 1.0);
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
in float v_coverage;
out vec4 f_color;

// PCG-style integer hash: the same pixel and primitive always give the same value.
float hash01(uvec3 k) {
    uint h = k.x * 747796405u + k.y * 2891336453u + k.z * 277803737u;
    h = ((h >> ((h >> 28u) + 4u)) ^ h) * 277803737u;
    h = (h >> 22u) ^ h;
    return float(h) * (1.0 / 4294967296.0);
}

void main() {
    vec4 alb = texture(u_albedo, v_albedo_st);
    if (v_thinning > alb.a * u_density) discard;
    if (hash01(uvec3(uvec2(gl_FragCoord.xy), uint(gl_PrimitiveID))) >= v_coverage) discard;
    vec3 t = safe_normalize(v_tangent, vec3(0.0, 0.0, 1.0));
    vec3 v = safe_normalize(u_eye - v_world, t);
    f_color = vec4(shade_strand(alb.rgb, t, v, u_spec_exp, mix(0.35, 1.0, clamp(v_height, 0.0, 1.0))), 1.0);
}
#endif
