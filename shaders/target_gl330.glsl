#version 330 core
// Desktop target (moderngl, OpenGL 3.3): textures are half-float, read as stored.
#define TEXEL_DIR(v) (v)
#define TEXEL_SHELL_SRC(v) (v)
#define TEXEL_FIN_SRC(v) (v)
