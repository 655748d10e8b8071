#pragma once
// The check an object's MJCF fragment (the body contents of each instance, docs/scenes.md)
// passes before it is pasted into the generated world: whole elements only, of the kinds a body
// may hold, with sizes a tabletop object can have. Pasted unchecked, `</body><body name="evil">`
// closed the object's body and opened another in the world (issue 23), and a 200 m box ran
// silently for minutes.

#include <string>

namespace odil::sim {

/// Largest geom size value accepted (m; MuJoCo's sizes are half-lengths or radii): a tabletop
/// object, with room for a support under it.
constexpr double kMaxFragmentGeomSizeM = 1.0;

/// "" if `fragment` is a sequence of whole XML elements (comments allowed) whose names are
/// among body, geom, site, joint, inertial, camera and light, every tag closed in order, no
/// text between them, every geom `size` value within (0, kMaxFragmentGeomSizeM] and every geom
/// `fromto` segment at most 2 kMaxFragmentGeomSizeM long;
/// otherwise what is wrong, with the fragment's line ("line 3: </body> closes an element the
/// fragment did not open").
std::string CheckMjcfFragment(const std::string& fragment);

}  // namespace odil::sim
