//! `render`: runs a continuous task from a hard reset under a policy and draws what happens, as
//! a PNG strip of evenly spaced frames or, for a `.gif` output, an animation.

use clap::Args as ClapArgs;
use lnt_envs::scene::{Geometry, Role, Scene};
use lnt_envs::task::{self, Task, TaskConfig};
use lnt_nn::PolicyNet;
use lnt_seeding as seeding;
use lnt_shared::checkpoint::Checkpoint;
use lnt_shared::cli::Failure;
use plotters::coord::Shift;
use plotters::prelude::*;
use rand::Rng as _;
use std::path::{Path, PathBuf};

/// Options of `render`.
#[derive(ClapArgs, Debug, Clone)]
pub struct Args {
    /// The task: cliff_cheetah, cliff_walker, pusher, ball_in_cup or peg_insertion.
    #[arg(long)]
    pub env: String,
    /// Who acts: `random` (uniform actions in [-1, 1]) or a checkpoint (or run directory) whose
    /// forward policy then acts without exploration noise.
    #[arg(long, default_value = "random")]
    pub policy: String,
    /// Env steps to run after the hard reset.
    #[arg(long)]
    pub steps: usize,
    /// Output file: `.png` for a strip of frames, `.gif` for an animation.
    #[arg(long)]
    pub out: PathBuf,
    /// Root seed of the env's start state and of the random policy.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Frames in a PNG strip (evenly spaced over the run, the first is the start state).
    #[arg(long, default_value_t = 8)]
    pub frames: usize,
    /// Steps between two GIF frames (default: about 150 frames over the run).
    #[arg(long)]
    pub every: Option<usize>,
    /// Cliff tasks: start the robot at this x (m), e.g. near the edge to watch a fall.
    #[arg(long)]
    pub start_x: Option<f64>,
    /// Height of a frame in pixels.
    #[arg(long, default_value_t = 260)]
    pub height: u32,
}

/// What one drawn frame shows.
struct Frame {
    scene: Scene,
    caption: String,
}

/// What a run did, besides its frames.
struct Run {
    frames: Vec<Frame>,
    /// The first step whose state was irreversible.
    irreversible_at: Option<usize>,
    /// The mean forward reward over the run.
    mean_forward: f64,
}

/// Runs `render`.
pub fn run(args: &Args) -> Result<(), Failure> {
    if args.steps == 0 {
        return Err(Failure::Input("--steps must be at least 1".into()));
    }
    if !(10..=2000).contains(&args.height) {
        return Err(Failure::Input(format!(
            "--height must be in 10..=2000 pixels, got {}",
            args.height
        )));
    }
    let gif = match args.out.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case("gif") => true,
        Some(e) if e.eq_ignore_ascii_case("png") => false,
        _ => {
            return Err(Failure::Input(format!(
                "--out {} must end in .png (a strip of frames) or .gif (an animation)",
                args.out.display()
            )));
        }
    };
    if !gif && !(1..=64).contains(&args.frames) {
        return Err(Failure::Input(format!(
            "--frames must be in 1..=64, got {}",
            args.frames
        )));
    }
    if args.every == Some(0) {
        return Err(Failure::Input("--every must be at least 1".into()));
    }
    let folder = args.out.parent().filter(|p| !p.as_os_str().is_empty());
    if let Some(folder) = folder.filter(|p| !p.is_dir()) {
        return Err(Failure::Input(format!(
            "--out {}: the directory {} does not exist",
            args.out.display(),
            folder.display()
        )));
    }
    if lnt_shared::tasks::is_gym(&args.env) {
        return Err(Failure::Input(format!(
            "render draws lnt's own tasks; {} is a Gymnasium env, which lnt cannot draw (use its render_mode in Python)",
            args.env
        )));
    }
    let config = TaskConfig {
        start_x: args.start_x,
        ..TaskConfig::default()
    };
    let mut env = task::make(&args.env, &config)?;
    let mut policy = Policy::of(args, env.as_ref())?;
    let wanted = frame_steps(args, gif);
    let run = simulate(env.as_mut(), args, &mut policy, &wanted);
    let frames = run.frames;
    crate::font::ensure_font().map_err(Failure::Runtime)?;
    let delay_ms = if gif {
        let every = wanted.get(1).copied().unwrap_or(1);
        ((env.control_dt() * every as f32 * 1000.0).round() as u32).max(20)
    } else {
        0
    };
    draw(&frames, &args.out, args.height, gif, delay_ms)
        .map_err(|e| Failure::Runtime(format!("cannot write {}: {e}", args.out.display())))?;
    let fate = match run.irreversible_at {
        Some(t) => format!("irreversible from step {t}"),
        None => "never irreversible".to_string(),
    };
    println!(
        "wrote {} ({} frames of {} over {} steps; mean r_f {:.3}; {fate})",
        args.out.display(),
        frames.len(),
        args.env,
        args.steps,
        run.mean_forward
    );
    Ok(())
}

/// The steps at which frames are taken (0 is the start state).
fn frame_steps(args: &Args, gif: bool) -> Vec<usize> {
    if gif {
        let every = args.every.unwrap_or((args.steps / 150).max(1));
        (0..=args.steps).step_by(every).collect()
    } else if args.frames == 1 {
        vec![args.steps]
    } else {
        let k = args.frames - 1;
        let mut v: Vec<usize> = (0..=k).map(|i| i * args.steps / k).collect();
        v.dedup();
        v
    }
}

/// Who acts in a rendered run.
enum Policy {
    /// Uniform actions in [-1, 1].
    Random(seeding::Rng, usize),
    /// A checkpoint's forward policy, without exploration noise.
    Forward(PolicyNet, usize),
}

impl Policy {
    /// `--policy random`, or the forward policy of the checkpoint (or run directory) it names.
    fn of(args: &Args, env: &dyn Task) -> Result<Self, Failure> {
        let dim = env.action_space().size();
        if args.policy == "random" {
            return Ok(Policy::Random(
                seeding::rng(args.seed, &["render", "policy"], 0),
                dim,
            ));
        }
        let checkpoint = Checkpoint::open(Path::new(&args.policy))
            .map_err(|e| Failure::Input(format!("--policy must be 'random' or a checkpoint: {e}")))?;
        let c = &checkpoint.manifest.config;
        if c.run.env != args.env {
            return Err(Failure::Input(format!(
                "the checkpoint '{}' holds a policy for {}, not {}",
                checkpoint.dir.display(),
                c.run.env,
                args.env
            )));
        }
        let obs = env.observation_space().size();
        let layout = c.snapshot_layout(obs, dim);
        let snapshot = checkpoint.snapshot(layout.hash(), layout.floats())?;
        Ok(Policy::Forward(
            PolicyNet::new(&layout.forward, layout.forward_actor(&snapshot)),
            dim,
        ))
    }

    fn act(&mut self, obs: &[f32]) -> Vec<f32> {
        match self {
            Policy::Random(rng, dim) => (0..*dim).map(|_| rng.random_range(-1.0..=1.0)).collect(),
            Policy::Forward(net, dim) => {
                let mut a = vec![0.0; *dim];
                net.act(obs, &mut a);
                a
            }
        }
    }
}

/// Runs the task from a hard reset under `policy` and keeps the scenes at `wanted` steps.
fn simulate(env: &mut dyn Task, args: &Args, policy: &mut Policy, wanted: &[usize]) -> Run {
    let reset = env.reset(Some(seeding::derive(args.seed, &["render", "env"], 0)));
    let mut obs = reset.obs.clone();
    let mut frames = Vec::with_capacity(wanted.len());
    let mut next = wanted.iter().peekable();
    let caption = |env: &dyn Task, step: usize, rf: Option<f32>, rr: f32, irr: bool| {
        let scene = env.scene().expect("lnt's own tasks draw themselves");
        let rf = rf.map_or("  -  ".to_string(), |r| format!("{r:.2}"));
        let mut text = format!("{} t={step} r_f={rf} r_r={rr:.2}", env.name());
        if rr > lnt_envs::spec::RESET_THRESHOLD {
            text.push_str(" S_reset");
        }
        if irr {
            text.push_str(" IRREVERSIBLE");
        }
        if !scene.caption.is_empty() {
            text.push_str(" | ");
            text.push_str(&scene.caption);
        }
        Frame { scene, caption: text }
    };
    if next.peek() == Some(&&0) {
        next.next();
        frames.push(caption(
            env,
            0,
            None,
            reset.reward_reset,
            reset.truth.irreversible,
        ));
    }
    let mut irreversible_at = reset.truth.irreversible.then_some(0);
    let mut sum_forward = 0.0f64;
    for step in 1..=args.steps {
        let action = policy.act(&obs);
        let s = env.step(&action);
        obs.clone_from(&s.obs);
        sum_forward += f64::from(s.reward_forward);
        if s.truth.irreversible && irreversible_at.is_none() {
            irreversible_at = Some(step);
        }
        if next.peek() == Some(&&step) {
            next.next();
            let mut f = caption(
                env,
                step,
                Some(s.reward_forward),
                s.reward_reset,
                s.truth.irreversible,
            );
            if s.truth.needs_hard_reset {
                f.caption.push_str(" BROKEN");
            }
            frames.push(f);
        }
    }
    Run {
        frames,
        irreversible_at,
        mean_forward: sum_forward / args.steps as f64,
    }
}

/// The pixel size of one frame of `scene` at `height` pixels (the window's aspect kept).
fn frame_size(scene: &Scene, height: u32) -> (u32, u32) {
    let w = scene.view_max[0] - scene.view_min[0];
    let h = scene.view_max[1] - scene.view_min[1];
    (((height as f32) * w / h).round().max(10.0) as u32, height)
}

fn draw(
    frames: &[Frame],
    out: &Path,
    height: u32,
    gif: bool,
    delay_ms: u32,
) -> Result<(), Box<dyn std::error::Error>> {
    let (fw, fh) = frame_size(&frames[0].scene, height);
    let caption_h = 18;
    if gif {
        let root = BitMapBackend::gif(out, (fw, fh + caption_h), delay_ms)?.into_drawing_area();
        for f in frames {
            draw_frame(&root, f, caption_h)?;
            root.present()?;
        }
    } else {
        let root = BitMapBackend::new(out, (fw * frames.len() as u32, fh + caption_h)).into_drawing_area();
        let cells = root.split_evenly((1, frames.len()));
        for (cell, f) in cells.iter().zip(frames) {
            draw_frame(cell, f, caption_h)?;
        }
        root.present()?;
    }
    Ok(())
}

fn color(role: Role) -> (RGBColor, bool) {
    match role {
        Role::Terrain => (RGBColor(170, 170, 170), true),
        Role::Robot => (RGBColor(40, 90, 200), true),
        Role::Object => (RGBColor(235, 140, 20), true),
        Role::Goal => (RGBColor(30, 160, 60), false),
        Role::Hazard => (RGBColor(200, 40, 40), true),
    }
}

/// The outline of a capsule, as a polygon.
fn capsule_outline(a: [f32; 2], b: [f32; 2], r: f32) -> Vec<(f32, f32)> {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let base = dy.atan2(dx);
    let mut pts = Vec::with_capacity(26);
    for (c, start) in [
        (b, base - std::f32::consts::FRAC_PI_2),
        (a, base + std::f32::consts::FRAC_PI_2),
    ] {
        for k in 0..=12 {
            let t = start + std::f32::consts::PI * k as f32 / 12.0;
            pts.push((c[0] + r * t.cos(), c[1] + r * t.sin()));
        }
    }
    pts
}

fn circle_outline(c: [f32; 2], r: f32) -> Vec<(f32, f32)> {
    (0..24)
        .map(|k| {
            let t = std::f32::consts::TAU * k as f32 / 24.0;
            (c[0] + r * t.cos(), c[1] + r * t.sin())
        })
        .collect()
}

fn draw_frame<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    frame: &Frame,
    caption_h: u32,
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    area.fill(&WHITE)?;
    let (top, body) = area.split_vertically(caption_h);
    top.draw_text(
        &frame.caption,
        &(crate::font::FONT, 12).into_font().color(&BLACK),
        (3, 3),
    )?;
    let s = &frame.scene;
    let mut chart = ChartBuilder::on(&body)
        .build_cartesian_2d(s.view_min[0]..s.view_max[0], s.view_min[1]..s.view_max[1])?;
    chart.configure_mesh().disable_mesh().disable_axes().draw()?;
    let order = [Role::Terrain, Role::Hazard, Role::Goal, Role::Object, Role::Robot];
    for role in order {
        let (rgb, filled) = color(role);
        for shape in s.shapes.iter().filter(|sh| sh.role == role) {
            let pts = match &shape.geometry {
                Geometry::Capsule { a, b, radius } => capsule_outline(*a, *b, *radius),
                Geometry::Circle { center, radius } => circle_outline(*center, *radius),
                Geometry::Polygon(p) => p.iter().map(|q| (q[0], q[1])).collect(),
                Geometry::Segment { a, b } => {
                    chart.draw_series(std::iter::once(PathElement::new(
                        vec![(a[0], a[1]), (b[0], b[1])],
                        BLACK.stroke_width(1),
                    )))?;
                    continue;
                }
            };
            if filled {
                chart.draw_series(std::iter::once(Polygon::new(pts.clone(), rgb.filled())))?;
            }
            let mut closed = pts;
            closed.push(closed[0]);
            chart.draw_series(std::iter::once(PathElement::new(
                closed,
                rgb.mix(0.9).stroke_width(1),
            )))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(env: &str, out: &Path) -> Args {
        Args {
            env: env.into(),
            policy: "random".into(),
            steps: 12,
            out: out.to_path_buf(),
            seed: 1,
            frames: 3,
            every: None,
            start_x: None,
            height: 60,
        }
    }

    #[test]
    fn draws_a_png_strip_and_a_gif_of_every_task() {
        let dir = std::env::temp_dir().join(format!("lnt-render-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for name in lnt_envs::task::TASKS {
            for ext in ["png", "gif"] {
                let out = dir.join(format!("{name}.{ext}"));
                run(&args(name, &out)).unwrap();
                let bytes = std::fs::read(&out).unwrap();
                let magic: &[u8] = if ext == "png" { b"\x89PNG" } else { b"GIF8" };
                assert!(bytes.starts_with(magic), "{name}.{ext}");
            }
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_requests_are_input_errors() {
        let out = std::env::temp_dir().join("lnt-render-never-written.png");
        let mut a = args("pusher", &out);
        a.policy = "checkpoints/forward.bin".into();
        let e = run(&a).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains("must be 'random' or a checkpoint"), "{e}");
        let e = run(&args("hopper", &out)).unwrap_err();
        assert!(
            e.exit_code() == 2 && e.to_string().contains("unknown task 'hopper'"),
            "{e}"
        );
        let mut a = args("pusher", &out.with_extension("jpg"));
        a.steps = 3;
        assert!(run(&a).unwrap_err().to_string().contains(".png"));
        let mut a = args("pusher", &out);
        a.start_x = Some(2.0);
        assert!(run(&a).unwrap_err().to_string().contains("start_x"));
        assert!(!out.exists());
    }
}
