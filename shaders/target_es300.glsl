#version 300 es
// Browser target (WebGL2, GLSL ES 3.00): one precision for both stages (uniforms they share
// must match), and 8-bit textures: a signed channel x is stored as x * 0.5 + 0.5, the
// colour-sourcing offsets over +-u_src_range (the asset's largest, so none is clipped).
precision highp float;
precision highp int;
precision highp sampler2DArray;
precision highp sampler3D;
uniform float u_src_range;
#define TEXEL_DIR(v) vec4((v).xyz * 2.0 - 1.0, (v).w)
#define TEXEL_SHELL_SRC(v) vec4(((v).xy * 2.0 - 1.0) * u_src_range, (v).zw)
#define TEXEL_FIN_SRC(v) vec4(((v).x * 2.0 - 1.0) * u_src_range, (v).yzw)
