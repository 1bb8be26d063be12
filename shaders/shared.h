// Structs and binding indices shared by C and GLSL: declared once here, never mirrored.
// C sees plain structs with _Static_assert on sizes/offsets; GLSL sees the same fields in std430/std140 layout.
// Rules that keep the two identical: only 4-byte scalars, vec4/uvec4/ivec4 and mat4 (no vec3 members, which
// std430 aligns to 16 bytes); pad every struct to a multiple of 16 bytes by hand.
#ifndef BOUNCE_SHARED_H
#define BOUNCE_SHARED_H

#if defined(__STDC__) || defined(__cplusplus)
#include <assert.h>
#include <stddef.h>
#include <stdint.h>
typedef struct { float x, y, z, w; } gvec4;
typedef struct { uint32_t x, y, z, w; } guvec4;
typedef struct { int32_t x, y, z, w; } givec4;
typedef struct { float m[16]; } gmat4;
typedef uint32_t guint;
#define vec4 gvec4
#define uvec4 guvec4
#define ivec4 givec4
#define mat4 gmat4
#define uint guint
#define SHARED_STRUCT(name) typedef struct name name; struct name
#define SHARED_SIZE(name, size) _Static_assert(sizeof(name) == (size), #name " size must match GLSL")
#define SHARED_OFFSET(name, field, off) _Static_assert(offsetof(name, field) == (off), #name "." #field " offset")
#else
#define SHARED_STRUCT(name) struct name
#define SHARED_SIZE(name, size)
#define SHARED_OFFSET(name, field, off)
#endif

// ---- section: common --------------------------------------------------------------------------------------
#define SHARED_PI 3.14159265358979323846

// ---- section: renderer (foundation: shadow maps, G-buffer, lighting) ---------------------------------------

// ---- section: sh (environment projection) -----------------------------------------------------------------

// ---- section: rt (BVH traversal, path tracer) -------------------------------------------------------------

// ---- section: prt (transport bake, relighting) ------------------------------------------------------------

// ---- section: rsm (reflective shadow maps, gather) ---------------------------------------------------------

#if defined(__STDC__) || defined(__cplusplus)
#undef vec4
#undef uvec4
#undef ivec4
#undef mat4
#undef uint
#endif
#endif
