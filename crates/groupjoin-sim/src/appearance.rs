//! Clothing colours and carried things (open umbrellas, suitcases) for simulated people,
//! and instructions that name the target by them ("Join the two people in red.", "Join
//! the group with the yellow umbrella."): the appearance cue of issue 15, which the
//! ranker reads from an RGB-D frame without SigLIP2 weights (the paper's section
//! "Hypothesis Ranking" has the image tower see what geometry cannot).
//!
//! [`dress`] works on a scene [`simulate_detailed`](crate::simulate_detailed) already
//! made, with its own random stream, so every geometric scene stays exactly what it was.
//! The shifted split holds out templates and colour names, as the rest of the broad
//! language does ([`Split`]).

use groupjoin_geometry::appearance::{
    BODY_HEIGHT, BODY_RADIUS, CarriedParams, ColourParams, Look, PersonView, person_look,
};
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
    /// The colour the instruction names: the target's clothing, or the carried thing's
    /// (`None` without an instruction, or for "the group with the umbrella").
    pub colour: Option<Colour>,
    /// What each person carries, in the scene's `people` order.
    pub carried: Vec<Option<Carrying>>,
    /// Who the instruction describes: every member of the target ([`Reference::Clothing`])
    /// or the one member holding the named thing ([`Reference::Carried`]). Ids.
    pub described: Vec<u32>,
}

/// How an instruction names the target by its appearance, if it does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Reference {
    /// It does not: the scene's own geometric instruction is kept.
    #[default]
    None,
    /// By the clothing colour all members wear ("the two people in red").
    Clothing,
    /// By a thing one member carries ("the group with the yellow umbrella").
    Carried,
}

/// A kind of thing people carry, as the renderer draws it and instructions name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CarriedKind {
    /// An open umbrella held over the head.
    Umbrella,
    /// A suitcase standing on the floor at the person's side.
    Suitcase,
}

impl CarriedKind {
    /// Every kind.
    pub const ALL: [Self; 2] = [Self::Umbrella, Self::Suitcase];

    /// A kind drawn uniformly from [`Self::ALL`].
    pub fn random<R: Rng + ?Sized>(rng: &mut R) -> Self {
        *pick(rng, &Self::ALL)
    }

    /// Names in the training language, then the shifted split's held-out names.
    pub fn names(self, split: Split) -> &'static [&'static str] {
        match (self, split) {
            (Self::Umbrella, Split::InDistribution) => {
                &["umbrella", "open umbrella", "brolly", "rain umbrella", "golf umbrella", "big umbrella"]
            }
            (Self::Umbrella, Split::Shifted) => &["parasol", "sunshade"],
            (Self::Suitcase, Split::InDistribution) => &[
                "suitcase",
                "rolling suitcase",
                "luggage bag",
                "travel bag",
                "roller bag",
                "wheeled case",
                "piece of luggage",
            ],
            (Self::Suitcase, Split::Shifted) => &["trolley case", "carry-on"],
        }
    }
}

/// A thing one person carries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Carrying {
    /// What it is.
    pub kind: CarriedKind,
    /// Its [`PALETTE`] colour.
    pub palette: usize,
    /// Its own shade.
    pub rgb: [u8; 3],
    /// Where it stands relative to the person's position (a suitcase at their side;
    /// zero for an umbrella over the head), metres.
    pub offset: [f64; 2],
}

/// Dresses `sim`'s people and gives some of them things to carry, named by `reference`:
/// - [`Reference::Clothing`]: the target group wears one colour nobody else in a group
///   wears, a third of scenes have one other person in it too (a bystander or another
///   group's member, so that the cue names a group, not a colour), and the instruction
///   names it by that colour;
/// - [`Reference::Carried`]: one member of the target carries a thing in a colour
///   nobody else's thing of that kind has (a third of scenes have an outsider carrying
///   the same kind in another colour, and the colour may be someone's clothing), and the
///   instruction names the thing, by its colour unless it is the only one of its kind;
/// - [`Reference::None`]: the target may wear one colour too, so that a uniform colour
///   alone does not give it away.
///
/// In every case a third of the other groups wear a colour of their own, and about one
/// person in eight carries something, so that carrying alone does not mark the target.
pub fn dress<R: Rng + ?Sized>(rng: &mut R, sim: &Simulated, split: Split, reference: Reference) -> Dressed {
    let refer = reference == Reference::Clothing;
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
    let described = if refer { sim.groups[0].members.clone() } else { Vec::new() };
    let carried: Vec<Option<Carrying>> = sim
        .scene
        .people
        .iter()
        .map(|p| {
            rng.random_bool(0.12).then(|| {
                let (kind, palette) = (CarriedKind::random(rng), rng.random_range(0..PALETTE.len()));
                carrying(rng, kind, palette, p.yaw)
            })
        })
        .collect();
    let mut dressed =
        Dressed { colours, palette: base, instruction, colour: refer.then_some(PALETTE[target]), carried, described };
    if reference == Reference::Carried {
        mark_by_carried(rng, sim, split, &mut dressed, &outsiders);
    }
    dressed
}

/// A thing of `kind` in `palette`'s colour, for a person facing `yaw`: a suitcase at
/// their left or right side (anywhere around them when their facing is unknown).
fn carrying<R: Rng + ?Sized>(rng: &mut R, kind: CarriedKind, palette: usize, yaw: Option<f64>) -> Carrying {
    let rgb = jitter(rng, PALETTE[palette % PALETTE.len()].rgb);
    let side = match yaw {
        Some(y) => y + if rng.random_bool(0.5) { 1.0 } else { -1.0 } * std::f64::consts::FRAC_PI_2,
        None => rng.random_range(0.0..std::f64::consts::TAU),
    };
    let offset = match kind {
        CarriedKind::Umbrella => [0.0, 0.0],
        CarriedKind::Suitcase => [SUITCASE_OFFSET * side.cos(), SUITCASE_OFFSET * side.sin()],
    };
    Carrying { kind, palette: palette % PALETTE.len(), rgb, offset }
}

/// How far a suitcase stands from its owner's axis, metres.
const SUITCASE_OFFSET: f64 = 0.42;

/// Gives one member of the target a thing nobody else has in its colour, and names it.
fn mark_by_carried<R: Rng + ?Sized>(
    rng: &mut R,
    sim: &Simulated,
    split: Split,
    dressed: &mut Dressed,
    outsiders: &[usize],
) {
    let people = &sim.scene.people;
    let members: Vec<usize> = (0..people.len()).filter(|&i| sim.groups[0].members.contains(&people[i].id)).collect();
    let Some(&holder) = members.get(rng.random_range(0..members.len().max(1))) else { return };
    let (kind, colour) = (CarriedKind::random(rng), rng.random_range(0..PALETTE.len()));
    // Nobody else holds the same thing in the same colour; the other members hold nothing
    // of the kind, so that one holder marks the group.
    for (i, c) in dressed.carried.iter_mut().enumerate() {
        if c.is_some_and(|c| c.kind == kind && (c.palette == colour || members.contains(&i))) {
            *c = None;
        }
    }
    dressed.carried[holder] = Some(carrying(rng, kind, colour, people[holder].yaw));
    if !outsiders.is_empty() && rng.random_bool(1.0 / 3.0) {
        let o = outsiders[rng.random_range(0..outsiders.len())];
        let other = other_than(rng, colour);
        dressed.carried[o] = Some(carrying(rng, kind, other, people[o].yaw));
    }
    let only_one = dressed.carried.iter().flatten().filter(|c| c.kind == kind).count() == 1;
    let by_colour = !only_one || rng.random_bool(0.6);
    let named = by_colour.then_some(PALETTE[colour]);
    dressed.instruction = Some(carried_instruction(rng, split, sim, kind, named));
    dressed.colour = named;
    dressed.described = vec![people[holder].id];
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
    let templates: &[&str] = match split {
        Split::InDistribution => &TEMPLATES,
        Split::Shifted => &SHIFTED_TEMPLATES,
    };
    let name = colour_word(rng, split, colour);
    let noun = *pick(rng, nouns(sim.groups[0].topology));
    let mut text = pick(rng, templates).replace("{c}", name).replace("{n}", count_word(sim)).replace("{g}", noun);
    if sim.groups[0].topology == Topology::Queue && rng.random_bool(0.3) {
        text = text.replace("Join", "Get in line with");
    }
    with_split_typos(rng, split, text)
}

/// One of `colour`'s names in `split`'s language.
fn colour_word<R: Rng + ?Sized>(rng: &mut R, split: Split, colour: Colour) -> &'static str {
    let names = match split {
        Split::InDistribution => colour.names,
        Split::Shifted => colour.shifted_names,
    };
    let name: &&'static str = pick(rng, names);
    name
}

/// The target's size as a word ("three"; "many" past the table).
fn count_word(sim: &Simulated) -> &'static str {
    NUMBER_WORDS.get(sim.groups[0].members.len()).copied().unwrap_or("many")
}

/// `text` with typing slips in a tenth of instructions (a fifth on the shifted split).
fn with_split_typos<R: Rng + ?Sized>(rng: &mut R, split: Split, text: String) -> String {
    let typos = if split == Split::Shifted { 0.2 } else { 0.1 };
    if rng.random_bool(typos) { with_typos(rng, &text, 0.3) } else { text }
}

/// Training templates naming the target by a thing one member carries; `{c}` is the
/// colour word (dropped with its space when the thing is named by kind alone), `{o}` the
/// thing, `{n}` a count, `{g}` a group noun.
const CARRIED_TEMPLATES: [&str; 40] = [
    "Join the group with the {c} {o}.",
    "Join the {g} with the {c} {o}.",
    "Go to the people with the {c} {o}.",
    "Join the ones where someone has a {c} {o}.",
    "Stand with the {g} that has the {c} {o}.",
    "Join the person with the {c} {o} and their group.",
    "Find the {c} {o} and join that group.",
    "Please join the {n} people with the {c} {o}.",
    "Join the group the {c} {o} belongs to.",
    "I'm with the people with the {c} {o}; take me there.",
    "Can you join the {g} with a {c} {o}?",
    "Take me to the {c} {o} group.",
    "Join my friends, the ones with the {c} {o}.",
    "Get me over to the group with the {c} {o}, please.",
    "The group with the {c} {o}: join them.",
    "Join whoever is with the {c} {o}.",
    "Join the {g} where one of them has a {c} {o}.",
    "Look for a {c} {o} and join those people.",
    "Join the {n} with the {c} {o}.",
    "Please go stand with the group that has a {c} {o}.",
    "Move over to the {g} with the {c} {o}.",
    "Join the group carrying a {c} {o}.",
    "My party has a {c} {o}; join them.",
    "Join up with the {g} that brought a {c} {o}.",
    "We're meeting the group with the {c} {o}.",
    "Join the {c} {o} people.",
    "Head for the people who have the {c} {o}.",
    "Go join the {g}, the one with a {c} {o}.",
    "Join the people around the person with the {c} {o}.",
    "The {c} {o} marks my group; join them.",
    "Join the group of the one holding the {c} {o}.",
    "Someone in my group has a {c} {o}; go join them.",
    "Join the {g} including the person with a {c} {o}.",
    "Find whoever owns the {c} {o} and join their group.",
    "Join the group standing with a {c} {o}.",
    "Take me to the people who brought the {c} {o}.",
    "Can you find the {c} {o} and join the group there?",
    "Join the group that came with a {c} {o}.",
    "See the {c} {o}? Join those people.",
    "Join the {n} people, one of them with a {c} {o}.",
];

/// Held-out templates of the shifted split.
const SHIFTED_CARRIED_TEMPLATES: [&str; 8] = [
    "Could you head over to whoever has the {c} {o}?",
    "The folks with a {c} {o} are my group; go join them.",
    "Spot the {c} {o} and join its group.",
    "Join the party that's got a {c} {o}.",
    "Over to the {g} with that {c} {o}, please.",
    "Take me to the {n} around the {c} {o}.",
    "My friends have a {c} {o}; join them.",
    "Join the bunch with the {c} {o}.",
];

/// An instruction naming `sim`'s target by a thing of `kind` one member carries, by
/// `colour` when given, in `split`'s language.
pub fn carried_instruction<R: Rng + ?Sized>(
    rng: &mut R,
    split: Split,
    sim: &Simulated,
    kind: CarriedKind,
    colour: Option<Colour>,
) -> String {
    let templates: &[&str] = match split {
        Split::InDistribution => &CARRIED_TEMPLATES,
        Split::Shifted => &SHIFTED_CARRIED_TEMPLATES,
    };
    let name = colour.map(|c| colour_word(rng, split, c));
    let thing = *pick(rng, kind.names(split));
    let noun = *pick(rng, nouns(sim.groups[0].topology));
    let template = pick(rng, templates);
    let text = match name {
        Some(c) => template.replace("{c}", c),
        None => template.replace("{c} ", ""),
    };
    let text = text.replace("{o}", thing).replace("{n}", count_word(sim)).replace("{g}", noun);
    with_split_typos(rng, split, text)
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

/// The scene as the renderer sees it: people as cylinders in their clothing colours and
/// what they carry (`dressed`; people without a position are left out), circular
/// obstacles as grey pillars, landmarks and polygon obstacles as low walls, all under
/// `lighting`.
pub fn world(scene: &Scene, dressed: &Dressed, lighting: &Lighting, max_range: f64) -> RenderScene {
    let colours = &dressed.colours;
    let grey = lighting.apply([110, 110, 110]);
    let mut cylinders: Vec<Cylinder> = scene
        .people
        .iter()
        .zip(colours)
        .filter_map(|(p, &c)| {
            let center = p.position()?;
            Some(Cylinder { center, radius: BODY_RADIUS, base: 0.0, height: BODY_HEIGHT, color: lighting.apply(c) })
        })
        .collect();
    for (p, c) in scene.people.iter().zip(&dressed.carried) {
        let (Some(at), Some(c)) = (p.position(), c) else { continue };
        let center = Point2::new(at.x + c.offset[0], at.y + c.offset[1]);
        let (radius, base, height) = match c.kind {
            CarriedKind::Umbrella => UMBRELLA,
            CarriedKind::Suitcase => SUITCASE,
        };
        cylinders.push(Cylinder { center, radius, base, height, color: lighting.apply(c.rgb) });
    }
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
                cylinders.push(Cylinder {
                    center: Point2::new(c.x, c.y),
                    radius: c.r,
                    base: 0.0,
                    height: 0.9,
                    color: grey,
                });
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

/// An open umbrella's canopy over its holder: radius, height of its rim above the
/// ground, depth, metres.
const UMBRELLA: (f64, f64, f64) = (0.45, 1.9, 0.22);
/// A suitcase standing on the floor: radius, base, height, metres (below the torso, whose
/// colour [`ColourParams`] reads above 0.5 m).
const SUITCASE: (f64, f64, f64) = (0.18, 0.0, 0.5);

/// What the robot's surround rig sees of each person: the [`world`] rendered from every
/// camera of `rig`, and each person's clothing colour and carried things read by
/// [`person_look`] from the first view that holds them whole, at the depth their
/// position gives. `None` for a person no view holds, or whom others hide. In the
/// scene's `people` order.
///
/// # Errors
/// The renderer's, for a bad rig.
pub fn observe(
    scene: &Scene,
    dressed: &Dressed,
    lighting: &Lighting,
    rig: &Rig,
) -> groupjoin_geometry::Result<Vec<Option<Look>>> {
    let robot = scene.robot.pose();
    let world = world(scene, dressed, lighting, rig.max_range);
    let mut seen = vec![None; scene.people.len()];
    let (colour, carried) = (ColourParams::default(), CarriedParams::default());
    for camera in rig.cameras()? {
        let frame = render_rgbd(&world, &camera, &robot, 0.001)?;
        for (i, p) in scene.people.iter().enumerate() {
            let Some(at) = p.position().filter(|_| seen[i].is_none()) else { continue };
            // `None` (not wholly in this view, or hidden) leaves the person to the next view.
            let view =
                PersonView { rgb: &frame.rgb, depth: &frame.depth, camera: &camera, robot: &robot, position: at };
            seen[i] = person_look(&view, None, &colour, &carried);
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
            let d = dress(&mut rng, &sim, Split::InDistribution, Reference::Clothing);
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
        let d = dress(&mut rng, &sim, Split::InDistribution, Reference::Clothing);
        let light = Lighting { brightness: 1.0, tint: [1.0; 3] };
        let seen = observe(&sim.scene, &d, &light, &Rig::default()).unwrap();
        let read: Vec<_> = seen.iter().zip(&d.colours).filter_map(|(s, c)| s.map(|s| (s.clothing, c))).collect();
        assert!(read.len() * 10 >= seen.len() * 7, "{} of {} people read", read.len(), seen.len());
        // Distance shading darkens, but the dominant channel survives.
        let argmax = |v: [f32; 3]| (0..3).max_by(|&a, &b| v[a].total_cmp(&v[b])).unwrap();
        let right = read.iter().filter(|(s, c)| argmax(*s) == argmax(c.map(f32::from))).count();
        assert!(right * 10 >= read.len() * 8, "{right} of {}", read.len());
    }

    #[test]
    fn one_member_carries_the_named_thing_and_the_rig_sees_it() {
        let params = SimParams::broad_grounding(Split::InDistribution);
        let light = Lighting { brightness: 1.0, tint: [1.0; 3] };
        let (mut holders_seen, mut holders, mut empty_seen, mut empty) = (0, 0, 0, 0);
        for seed in 0..12 {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let sim = simulate_detailed(&mut rng, &params, "a").unwrap();
            let d = dress(&mut rng, &sim, Split::InDistribution, Reference::Carried);
            assert_eq!(d.described.len(), 1);
            let holder = sim.scene.people.iter().position(|p| p.id == d.described[0]).unwrap();
            assert!(sim.groups[0].members.contains(&d.described[0]));
            let thing = d.carried[holder].unwrap();
            let text = d.instruction.clone().unwrap();
            if let Some(c) = d.colour {
                assert_eq!(c, PALETTE[thing.palette]);
                let same = d.carried.iter().flatten().filter(|o| o.kind == thing.kind && o.palette == thing.palette);
                assert_eq!(same.count(), 1, "{text}");
            }
            let seen = observe(&sim.scene, &d, &light, &Rig::default()).unwrap();
            for (i, look) in seen.iter().enumerate() {
                let Some(look) = look else { continue };
                let at = match d.carried[i].map(|c| c.kind) {
                    Some(CarriedKind::Umbrella) => look.overhead,
                    Some(CarriedKind::Suitcase) => look.beside,
                    None => {
                        empty += 1;
                        empty_seen += usize::from(look.overhead.or(look.beside).is_some());
                        continue;
                    }
                };
                holders += 1;
                holders_seen += usize::from(at.is_some());
            }
        }
        // Umbrellas always show over a visible head; a suitcase may stand behind its owner.
        // A neighbour's umbrella or suitcase can reach over or beside the empty-handed.
        assert!(holders_seen * 10 >= holders * 6, "{holders_seen} of {holders} carried things seen");
        eprintln!("carried seen {holders_seen}/{holders}, empty-handed seen carrying {empty_seen}/{empty}");
        assert!(empty_seen * 8 <= empty, "{empty_seen} of {empty} empty-handed people seen carrying");
    }

    #[test]
    fn without_a_reference_nothing_is_said() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let sim = simulate_detailed(&mut rng, &SimParams::grounding(), "a").unwrap();
        let d = dress(&mut rng, &sim, Split::Shifted, Reference::None);
        assert_eq!(d.colours.len(), sim.scene.people.len());
        assert!(d.instruction.is_none() && d.colour.is_none());
    }
}
