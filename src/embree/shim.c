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
