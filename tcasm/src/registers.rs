//! The texture machine's registers: the pixel inputs the rasterizer leaves in pixel memory,
//! the outputs that shading reads, and scratch registers (any other name).

/// A pixel input register: read-only to a texture program.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InputReg {
    pub name: &'static str,
    pub doc: &'static str,
}

/// What an output register holds until a program writes it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Default {
    /// A copy of an input register.
    Input(&'static str),
    /// A constant, in the default format's raw units.
    Raw(i64),
}

/// A shading output register.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OutputReg {
    pub name: &'static str,
    pub default: Default,
    pub doc: &'static str,
}

const ONE: i64 = 1 << 16;

pub const INPUTS: &[InputReg] = &[
    InputReg { name: "U", doc: "texture coordinate u (after the z divide)" },
    InputReg { name: "V", doc: "texture coordinate v (after the z divide)" },
    InputReg { name: "D", doc: "texture scale factor, max(|u_x|+|u_y|, |v_x|+|v_y|)" },
    InputReg { name: "Time", doc: "time in seconds, for animated textures" },
    InputReg { name: "N_X", doc: "surface normal, x (eye space)" },
    InputReg { name: "N_Y", doc: "surface normal, y" },
    InputReg { name: "N_Z", doc: "surface normal, z" },
    InputReg { name: "I_Red", doc: "intrinsic colour of the polygon, red" },
    InputReg { name: "I_Green", doc: "intrinsic colour, green" },
    InputReg { name: "I_Blue", doc: "intrinsic colour, blue" },
    InputReg { name: "E_X", doc: "unit vector from the surface towards the eye, x (eye space)" },
    InputReg { name: "E_Y", doc: "eye vector, y" },
    InputReg { name: "E_Z", doc: "eye vector, z" },
    InputReg { name: "Dist", doc: "distance from the eye to the surface, in scene units" },
];

pub const OUTPUTS: &[OutputReg] = &[
    OutputReg { name: "D_Red", default: Default::Input("I_Red"), doc: "diffuse colour, red" },
    OutputReg { name: "D_Green", default: Default::Input("I_Green"), doc: "diffuse colour, green" },
    OutputReg { name: "D_Blue", default: Default::Input("I_Blue"), doc: "diffuse colour, blue" },
    OutputReg { name: "S_Red", default: Default::Raw(ONE), doc: "specular colour, red" },
    OutputReg { name: "S_Green", default: Default::Raw(ONE), doc: "specular colour, green" },
    OutputReg { name: "S_Blue", default: Default::Raw(ONE), doc: "specular colour, blue" },
    OutputReg { name: "Sharpness", default: Default::Raw(16 * ONE), doc: "specular exponent" },
    OutputReg { name: "Opacity", default: Default::Raw(ONE), doc: "opacity: 0 transparent, 1 opaque" },
    OutputReg { name: "P_X", default: Default::Input("N_X"), doc: "perturbed normal, x" },
    OutputReg { name: "P_Y", default: Default::Input("N_Y"), doc: "perturbed normal, y" },
    OutputReg { name: "P_Z", default: Default::Input("N_Z"), doc: "perturbed normal, z" },
];

/// What a program is for: the pass of the frame it runs in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Pass {
    /// A texture program: it runs over the pixels of its texture-id, and each output
    /// register starts at its [`Default`].
    #[default]
    Texture,
    /// The lighting program: it runs over every covered pixel after the texture passes,
    /// and each output register starts at what the pixel's texture program left in it
    /// (an input of the same name). What it leaves in `D_Red`, `D_Green` and `D_Blue` is
    /// the pixel's colour.
    Lighting,
}

impl Pass {
    pub fn name(self) -> &'static str {
        match self {
            Pass::Texture => "texture",
            Pass::Lighting => "lighting",
        }
    }
}

pub fn input(name: &str) -> Option<&'static InputReg> {
    INPUTS.iter().find(|r| r.name == name)
}

pub fn output(name: &str) -> Option<&'static OutputReg> {
    OUTPUTS.iter().find(|r| r.name == name)
}

/// A machine register whose name differs from `name` only in case, for "did you mean".
pub fn near_miss(name: &str) -> Option<&'static str> {
    INPUTS
        .iter()
        .map(|r| r.name)
        .chain(OUTPUTS.iter().map(|r| r.name))
        .find(|n| *n != name && n.eq_ignore_ascii_case(name))
}
