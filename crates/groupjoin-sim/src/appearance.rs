//! Clothing colours for simulated people, and instructions that name the target by them
//! ("Join the two people in red."): the appearance cue of issue 15, which the ranker
//! reads from an RGB-D frame without SigLIP2 weights (the paper's section "Hypothesis
//! Ranking" has the image tower see what geometry cannot).
//!
//! [`dress`] works on a scene [`simulate_detailed`](crate::simulate_detailed) already
//! made, with its own random stream, so every geometric scene stays exactly what it was.
//! The shifted split holds out templates and colour names, as the rest of the broad
//! language does ([`Split`]).

use groupjoin_geometry::appearance::{BODY_HEIGHT, BODY_RADIUS, ColourParams, body_box, person_colour};
use groupjoin_geometry::math::Point2;
use groupjoin_geometry::render::{Cylinder, RenderScene, Wall, render_rgbd};
use groupjoin_geometry::{Camera, Intrinsics, Mount};
use groupjoin_scene::{ObstacleSpec, Scene, Topology};
use rand::{Rng, RngExt};

use crate::Simulated;
use crate::language::{nouns, pick};
use crate::phrasing::{NUMBER_WORDS, Split, with_typos};

/// A clothing colour: its base RGB, its names in the training language and the held-out
/// names of the shifted split.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Colour {
    /// The plain name (always one of `names`).
    pub name: &'static str,
    /// Names the training language uses.
    pub names: &'static [&'static str],
    /// Names only the shifted split uses.
    pub shifted_names: &'static [&'static str],
    /// Base colour; each person's is jittered around it.
    pub rgb: [u8; 3],
}

const fn colour(names: &'static [&'static str], shifted_names: &'static [&'static str], rgb: [u8; 3]) -> Colour {
    Colour { name: names[0], names, shifted_names, rgb }
}

/// The colours people wear. Names are distinct enough that a person's colour reads as
/// one of them under the renderer's distance shading.
pub const PALETTE: [Colour; 10] = [
    colour(&["red", "cherry red", "ruby", "brick red"], &["scarlet", "crimson"], [205, 35, 35]),
    colour(&["blue", "azure", "sapphire", "bright blue"], &["cobalt", "royal blue"], [35, 70, 210]),
    colour(&["green", "lime green", "grass green", "forest green"], &["emerald", "jade"], [35, 160, 60]),
    colour(&["yellow", "golden yellow", "sunflower yellow", "mustard"], &["lemon", "canary yellow"], [235, 215, 45]),
    colour(&["orange", "amber", "pumpkin orange"], &["tangerine", "bright orange"], [245, 135, 25]),
    colour(&["purple", "plum", "grape", "deep purple"], &["violet", "lilac"], [135, 45, 170]),
    colour(&["pink", "fuchsia", "baby pink", "bubblegum pink"], &["rose", "hot pink"], [245, 140, 190]),
    colour(&["white", "snow white", "ivory"], &["cream", "off-white"], [238, 238, 232]),
    colour(&["black", "ink black", "coal black"], &["jet black", "charcoal"], [28, 28, 30]),
    colour(&["brown", "chestnut", "walnut", "coffee brown"], &["chocolate", "tan"], [125, 80, 40]),
];

/// Training templates; `{c}` is the colour word, `{n}` a count, `{g}` a group noun.
const TEMPLATES: [&str; 38] = [
    "Join the people in {c}.",
    "Join the group wearing {c}.",
    "Go stand with the people dressed in {c}.",
    "Join the {n} people in {c}.",
    "Please join the {g} in {c} shirts.",
    "Join the {g} wearing {c} jackets.",
    "Can you join the ones in {c}?",
    "Stand with the {c} group.",
    "Find the people in {c} tops and join them.",
    "Join the {n} wearing {c}.",
    "Go to the group in {c}.",
    "Join those dressed in {c}, please.",
    "The people in {c}: join them.",
    "Get over to the {g} in {c}.",
    "People in {c}, join them.",
    "Join the {c} hoodies.",
    "I'm meeting the people in {c} t-shirts.",
    "Please take me to the {n} people wearing {c}.",
    "Join the folks dressed all in {c}.",
    "Could you join the group in {c} sweaters?",
    "Bring me to the ones wearing {c}.",
    "Join the {g} where everyone wears {c}.",
    "The {c} group, please.",
    "Join them, the people in {c}.",
    "Go join the {n} in the {c} tops.",
    "Would you join the people wearing {c} clothes?",
    "I need to join my friends in {c}.",
    "Join the ones with {c} jackets on.",
    "Move to the group dressed in {c}.",
    "Join the {g} of people in {c}.",
    "Take me over to everyone in {c}.",
    "Join the {n} in {c} uniforms.",
    "Can we join the people in the {c} shirts?",
    "Stand next to the people wearing {c}.",
    "Join up with the people in {c}.",
    "Join the group in {c} dresses.",
    "Let me join the people dressed in {c}.",
    "My group is the one in {c}; join them.",
];

/// Held-out templates of the shifted split.
const SHIFTED_TEMPLATES: [&str; 8] = [
    "Could you go over to the folks in {c} outfits?",
    "I'm with the {c} team, take me to them.",
    "Head for the {g} whose clothes are {c}.",
    "Join everyone in {c} over there.",
    "Take me to the {n} in matching {c}.",
    "My friends are the ones in {c} coats.",
    "Over to the {c} shirts, please.",
    "Let's join the group all in {c}.",
];

/// A scene's clothing and, when asked for, its appearance instruction.
#[derive(Debug, Clone, PartialEq)]
pub struct Dressed {
    /// Each person's RGB, in the scene's `people` order.
    pub colours: Vec<[u8; 3]>,
    /// Each person's [`PALETTE`] index (the colour their RGB is a shade of), in the same
    /// order.
    pub palette: Vec<usize>,
    /// The instruction naming the target by its colour (`None` when not asked for).
    pub instruction: Option<String>,
    /// The target's colour (always set when `instruction` is).
    pub colour: Option<Colour>,
}

/// Dresses `sim`'s people. With `refer`, the target group wears one colour nobody else
/// in a group wears, a third of scenes have one other person in it too (a bystander or
/// another group's member, so that the cue names a group, not a colour), and the
/// instruction names it by that colour; a third of the other groups wear a colour of
/// their own. Without `refer` the target may wear one colour too, so that a uniform
/// colour alone does not give it away.
pub fn dress<R: Rng + ?Sized>(rng: &mut R, sim: &Simulated, split: Split, refer: bool) -> Dressed {
    let ids: Vec<u32> = sim.scene.people.iter().map(|p| p.id).collect();
    let index = |id: u32| ids.iter().position(|&i| i == id);
    let target = rng.random_range(0..PALETTE.len());
    let mut base: Vec<usize> = (0..ids.len()).map(|_| other_than(rng, target)).collect();
    for (g, group) in sim.groups.iter().enumerate() {
        let uniform = if g == 0 { refer || rng.random_bool(0.3) } else { rng.random_bool(0.3) };
        if uniform {
            let c = if g == 0 { target } else { other_than(rng, target) };
            group.members.iter().filter_map(|&m| index(m)).for_each(|i| base[i] = c);
        }
    }
    let outsiders: Vec<usize> = (0..ids.len()).filter(|&i| !sim.groups[0].members.contains(&ids[i])).collect();
    if refer && !outsiders.is_empty() && rng.random_bool(1.0 / 3.0) {
        base[outsiders[rng.random_range(0..outsiders.len())]] = target;
    }
    let colours = base.iter().map(|&c| jitter(rng, PALETTE[c].rgb)).collect();
    let instruction = refer.then(|| instruction(rng, split, sim, PALETTE[target]));
    Dressed { colours, palette: base, instruction, colour: refer.then_some(PALETTE[target]) }
}

/// A palette index other than `not`.
fn other_than<R: Rng + ?Sized>(rng: &mut R, not: usize) -> usize {
    let k = rng.random_range(0..PALETTE.len() - 1);
    if k >= not { k + 1 } else { k }
}

/// A person's own shade of `rgb`: clothes are not the palette's exact colour.
fn jitter<R: Rng + ?Sized>(rng: &mut R, rgb: [u8; 3]) -> [u8; 3] {
    let common: i32 = rng.random_range(-20..=20);
    rgb.map(|c| (i32::from(c) + common + rng.random_range(-12..=12)).clamp(0, 255) as u8)
}

/// An instruction naming `sim`'s target by `colour`, in `split`'s language.
pub fn instruction<R: Rng + ?Sized>(rng: &mut R, split: Split, sim: &Simulated, colour: Colour) -> String {
    let (templates, name): (&[&str], &str) = match split {
        Split::InDistribution => (&TEMPLATES, *pick(rng, colour.names)),
        Split::Shifted => (&SHIFTED_TEMPLATES, *pick(rng, colour.shifted_names)),
    };
    let size = sim.groups[0].members.len();
    let count = NUMBER_WORDS.get(size).copied().unwrap_or("many").to_owned();
    let noun = *pick(rng, nouns(sim.groups[0].topology));
    let mut text = pick(rng, templates).replace("{c}", name).replace("{n}", &count).replace("{g}", noun);
    if sim.groups[0].topology == Topology::Queue && rng.random_bool(0.3) {
        text = text.replace("Join", "Get in line with");
    }
    let typos = if split == Split::Shifted { 0.2 } else { 0.1 };
    if rng.random_bool(typos) { with_typos(rng, &text, 0.3) } else { text }
}

/// The surround camera rig [`observe`] renders with: `cameras` views evenly around the
/// robot, each `width` x `height` pixels with a 90° horizontal field, overlapping so that
/// everyone within range is wholly inside one view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rig {
    /// Number of views (default `6`).
    pub cameras: usize,
    /// Image width, pixels (default `160`).
    pub width: u32,
    /// Image height, pixels (default `120`).
    pub height: u32,
    /// Camera height above the ground, metres (default `1.3`).
    pub mount_height: f64,
    /// Farthest depth reading, metres (default `20`).
    pub max_range: f64,
}

impl Default for Rig {
    fn default() -> Self {
        Self { cameras: 6, width: 160, height: 120, mount_height: 1.3, max_range: 20.0 }
    }
}

impl Rig {
    /// The rig's cameras.
    ///
    /// # Errors
    /// [`groupjoin_geometry::GeometryError::InvalidCamera`] for a zero size.
    pub fn cameras(&self) -> groupjoin_geometry::Result<Vec<Camera>> {
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        let k = Intrinsics {
            width: self.width,
            height: self.height,
            fx: w / 2.0,
            fy: w / 2.0,
            cx: w / 2.0 - 0.5,
            cy: h / 2.0 - 0.5,
        };
        (0..self.cameras.max(1))
            .map(|i| {
                let yaw = i as f64 * std::f64::consts::TAU / self.cameras.max(1) as f64;
                Camera::try_new(k, Mount { z: self.mount_height, pitch: 0.05, yaw, ..Mount::default() })
            })
            .collect()
    }
}

/// How a scene is lit: a brightness and a per-channel tint multiply every colour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lighting {
    /// Overall brightness (1 is the palette's).
    pub brightness: f64,
    /// Per-channel gain.
    pub tint: [f64; 3],
}

impl Lighting {
    /// Random lighting for `split`: brightness 0.8 to 1.1 and tints within 5 % in
    /// distribution; 0.65 to 1.2 and 10 % on the shifted split.
    pub fn random<R: Rng + ?Sized>(rng: &mut R, split: Split) -> Self {
        let (lo, hi, tint) = match split {
            Split::InDistribution => (0.8, 1.1, 0.05),
            Split::Shifted => (0.65, 1.2, 0.1),
        };
        Self {
            brightness: rng.random_range(lo..hi),
            tint: std::array::from_fn(|_| rng.random_range(1.0 - tint..1.0 + tint)),
        }
    }

    fn apply(&self, rgb: [u8; 3]) -> [u8; 3] {
        std::array::from_fn(|k| (f64::from(rgb[k]) * self.brightness * self.tint[k]).round().clamp(0.0, 255.0) as u8)
    }
}

/// The scene as the renderer sees it: people as cylinders in their `colours` (the
/// scene's `people` order; people without a position are left out), circular obstacles
/// as grey pillars, landmarks and polygon obstacles as low walls, all under `lighting`.
pub fn world(scene: &Scene, colours: &[[u8; 3]], lighting: &Lighting, max_range: f64) -> RenderScene {
    let grey = lighting.apply([110, 110, 110]);
    let mut cylinders: Vec<Cylinder> = scene
        .people
        .iter()
        .zip(colours)
        .filter_map(|(p, &c)| {
            let center = p.position()?;
            Some(Cylinder { center, radius: BODY_RADIUS, height: BODY_HEIGHT, color: lighting.apply(c) })
        })
        .collect();
    let mut walls = Vec::new();
    let mut outline = |poly: &[[f64; 2]], height: f64| {
        for (k, a) in poly.iter().enumerate() {
            let b = poly[(k + 1) % poly.len()];
            walls.push(Wall { a: Point2::new(a[0], a[1]), b: Point2::new(b[0], b[1]), height, color: grey });
        }
    };
    for o in &scene.obstacles {
        match o {
            ObstacleSpec::Circle(c) => {
                cylinders.push(Cylinder { center: Point2::new(c.x, c.y), radius: c.r, height: 0.9, color: grey });
            }
            ObstacleSpec::Polygon(poly) => outline(poly, 0.9),
        }
    }
    scene.landmarks.iter().for_each(|l| outline(&l.polygon, 1.0));
    RenderScene {
        cylinders,
        walls,
        floor_color: lighting.apply([150, 140, 125]),
        sky_color: lighting.apply([200, 210, 225]),
        max_range,
    }
}

/// What the robot's surround rig sees of each person's clothing: the [`world`] rendered
/// from every camera of `rig`, and each person's colour read by [`person_colour`] from
/// the first view that holds them whole, at the depth their position gives. `None` for a
/// person no view holds, or whom others hide. In the scene's `people` order.
///
/// # Errors
/// The renderer's, for a bad rig.
pub fn observe(
    scene: &Scene,
    colours: &[[u8; 3]],
    lighting: &Lighting,
    rig: &Rig,
) -> groupjoin_geometry::Result<Vec<Option<[f32; 3]>>> {
    let robot = scene.robot.pose();
    let world = world(scene, colours, lighting, rig.max_range);
    let mut seen = vec![None; scene.people.len()];
    for camera in rig.cameras()? {
        let frame = render_rgbd(&world, &camera, &robot, 0.001)?;
        for (i, p) in scene.people.iter().enumerate() {
            let Some(at) = p.position().filter(|_| seen[i].is_none()) else { continue };
            let Some((bbox, axis)) = body_box(&camera, &robot, at) else { continue };
            seen[i] = person_colour(&frame.rgb, &frame.depth, &bbox, Some(axis), &ColourParams::default());
        }
    }
    Ok(seen)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{SimParams, simulate_detailed};
    use rand::SeedableRng;

    #[test]
    fn the_target_alone_is_uniformly_in_the_named_colour() {
        let params = SimParams::broad_grounding(Split::InDistribution);
        for seed in 0..20 {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let sim = simulate_detailed(&mut rng, &params, "a").unwrap();
            let d = dress(&mut rng, &sim, Split::InDistribution, true);
            let colour = d.colour.unwrap();
            let near =
                |rgb: [u8; 3]| rgb.iter().zip(colour.rgb).all(|(&a, b)| (i32::from(a) - i32::from(b)).abs() <= 32);
            let ids: Vec<u32> = sim.scene.people.iter().map(|p| p.id).collect();
            for (i, id) in ids.iter().enumerate() {
                if sim.groups[0].members.contains(id) {
                    assert!(near(d.colours[i]), "member {id} wears {:?}, not {}", d.colours[i], colour.name);
                }
            }
            let others = ids.iter().zip(&d.colours).filter(|(id, c)| !sim.groups[0].members.contains(id) && near(**c));
            assert!(others.count() <= 1, "seed {seed}: more than one outsider in the named colour");
            let text = d.instruction.unwrap();
            assert!(text.contains(colour.name) || text.len() > 8, "{text}");
        }
    }

    #[test]
    fn the_rig_reads_the_colours_people_wear() {
        let params = SimParams::broad_grounding(Split::InDistribution);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let sim = simulate_detailed(&mut rng, &params, "a").unwrap();
        let d = dress(&mut rng, &sim, Split::InDistribution, true);
        let light = Lighting { brightness: 1.0, tint: [1.0; 3] };
        let seen = observe(&sim.scene, &d.colours, &light, &Rig::default()).unwrap();
        let read: Vec<_> = seen.iter().zip(&d.colours).filter_map(|(s, c)| s.map(|s| (s, c))).collect();
        assert!(read.len() * 10 >= seen.len() * 7, "{} of {} people read", read.len(), seen.len());
        // Distance shading darkens, but the dominant channel survives.
        let argmax = |v: [f32; 3]| (0..3).max_by(|&a, &b| v[a].total_cmp(&v[b])).unwrap();
        let right = read.iter().filter(|(s, c)| argmax(*s) == argmax(c.map(f32::from))).count();
        assert!(right * 10 >= read.len() * 8, "{right} of {}", read.len());
    }

    #[test]
    fn without_a_reference_nothing_is_said() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let sim = simulate_detailed(&mut rng, &SimParams::grounding(), "a").unwrap();
        let d = dress(&mut rng, &sim, Split::Shifted, false);
        assert_eq!(d.colours.len(), sim.scene.people.len());
        assert!(d.instruction.is_none() && d.colour.is_none());
    }
}
