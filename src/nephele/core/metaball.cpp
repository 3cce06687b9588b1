#include "nephele/core/metaball.h"

namespace nephele {

float evalDensity(std::span<const Metaball> balls, std::array<float, 3> p) {
    float sum = 0.0f;
    for (const Metaball& m : balls) {
        float dx = p[0] - m.center[0], dy = p[1] - m.center[1], dz = p[2] - m.center[2];
        float s = (dx * dx + dy * dy + dz * dz) / (m.radius * m.radius);
        sum += m.density * fieldFunction(s);
    }
    return sum;
}

}  // namespace nephele
