// OpenGL 3 entry points for the station's own few GL calls (framebuffer binds, pixel reads,
// textures). <GL/gl.h> alone does not declare the GL 3 functions; Mesa's libGL exports them,
// so the prototypes from <GL/glext.h> are enough (ImGui's backend and VTK load their own).
#pragma once

#ifndef GL_GLEXT_PROTOTYPES
#define GL_GLEXT_PROTOTYPES 1
#endif
#include <GL/gl.h>
#include <GL/glext.h>
