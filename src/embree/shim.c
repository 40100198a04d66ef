/* C shim for the parts of Embree 3's API that bindgen cannot bind: inline functions and
 * macros. Compiled by build.rs with the cc crate. */
#include <stddef.h>
#include "rtcore.h"

/* rtcInitIntersectContext is RTC_FORCEINLINE in the header, so it has no symbol in
 * libembree3; this wraps it and then sets the context flags (RTCIntersectContextFlags). */
void penumbra_init_context(struct RTCIntersectContext *context, unsigned flags)
{
    rtcInitIntersectContext(context);
    context->flags = (enum RTCIntersectContextFlags)flags;
}

/* RTC_INVALID_GEOMETRY_ID is a cast macro that bindgen omits. */
unsigned penumbra_invalid_geometry_id(void)
{
    return RTC_INVALID_GEOMETRY_ID;
}

/* Size and alignment of the structures the wrapper passes to Embree, as the C compiler sees
 * them, so that a unit test can compare them with the bindgen layout. Returns 0 for an
 * unknown code. */
size_t penumbra_layout(int which, int want_align)
{
#define PENUMBRA_LAYOUT(T) return want_align ? _Alignof(T) : sizeof(T)
    switch (which) {
    case 0: PENUMBRA_LAYOUT(struct RTCIntersectContext);
    case 1: PENUMBRA_LAYOUT(struct RTCRay);
    case 2: PENUMBRA_LAYOUT(struct RTCRayHit);
    case 3: PENUMBRA_LAYOUT(struct RTCRay8);
    case 4: PENUMBRA_LAYOUT(struct RTCRayHit8);
    case 5: PENUMBRA_LAYOUT(struct RTCRay16);
    case 6: PENUMBRA_LAYOUT(struct RTCRayHit16);
    case 7: PENUMBRA_LAYOUT(struct RTCBounds);
    default: return 0;
    }
#undef PENUMBRA_LAYOUT
}

/* The receiver-exclusion filter (src/embree/mod.rs, Scene::occluded_stream_excluding).
 * The context is the first member of this extension, so Embree's context pointer is also a
 * pointer to it. `geom_base[g]` is the number of triangles in geometries before g, so that
 * `geom_base[g] + primID` numbers every triangle of the scene; a ray's `id` holds that number
 * for the triangle the ray leaves (its receiver), which it must never hit: Embree intersects
 * in f32 relative to the ray origin, and a triangle huge against that precision reports the
 * ray's own start point as a hit. Any other id (0xFFFFFFFF) excludes nothing. Pure C, so
 * nothing can unwind into Embree. */
struct penumbra_exclude_context {
    struct RTCIntersectContext context;
    const unsigned *geom_base;
    unsigned geom_count;
};

void penumbra_exclude_filter(const struct RTCFilterFunctionNArguments *args)
{
    const struct penumbra_exclude_context *c =
        (const struct penumbra_exclude_context *)args->context;
    const unsigned N = args->N;
    /* The N-wide layouts of rtcore_ray.h (RTCRayN_id, RTCHitN_primID, RTCHitN_geomID), whose
     * accessors are C++ only. */
    const unsigned *ray = (const unsigned *)args->ray;
    const unsigned *hit = (const unsigned *)args->hit;
    for (unsigned i = 0; i < N; i++) {
        if (args->valid[i] != -1)
            continue;
        unsigned g = hit[6 * N + i];
        if (g < c->geom_count && c->geom_base[g] + hit[5 * N + i] == ray[10 * N + i])
            args->valid[i] = 0;
    }
}
