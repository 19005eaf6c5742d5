//! [`Bridge`]: one world and the bus around it — the latest `cmd_vel` (`/motor/cmd_vel`) and
//! the e-stop (`estop`, `/teleop/estop`) in, every sensor that falls due out, each on the
//! topic the context's table names. The node paces it on the wall clock, the batch runner on
//! simulated time; the bridge itself reads no clock but the world's.

use std::sync::Arc;

use mecha10_core::messages::{EStop, Image, Twist};
use mecha10_core::messaging::{Publisher, TopicPath};
use mecha10_core::Context;
use mecha10_sim::{Arena, StepInfo, World};

/// The publishers of the simulator's outputs.
struct Outputs {
    odom: Arc<Publisher>,
    obstacle: Arc<Publisher>,
    scan: Arc<Publisher>,
    imu: Arc<Publisher>,
    state: Arc<Publisher>,
    camera: Arc<Publisher>,
    arena: Arc<Publisher>,
}

/// How often the arena goes out again, simulated seconds: a late subscriber (a recorder, a
/// Foxglove client) has it within this long.
const ARENA_EVERY: f64 = 1.0;

/// The simulator bridged to a bus.
pub(crate) struct Bridge {
    world: World,
    outputs: Outputs,
    /// Where the commands come from: the context's `cmd_vel` and `estop` inputs, drained
    /// every step. (A second subscription of its own would leave an input unread, and a
    /// reliable one, as `estop` is, would then hold its publishers back.)
    ctx: Context,
    /// The topic of `cmd_vel`, for the log.
    cmd_vel_topic: TopicPath,
    /// The topic of `estop`, for the log.
    estop_topic: TopicPath,
    /// Whether the e-stop holds the rover still: latched from an `{"engaged": true}` until
    /// an `{"engaged": false}`, as a motor driver's e-stop input is.
    estop: bool,
    command: Twist,
    /// Simulated time the last command arrived.
    command_at: Option<f64>,
    command_timeout: f64,
    timed_out: bool,
    camera: bool,
    image: Image,
    /// What `/sim/arena` carries, made once.
    arena: Arena,
    /// Simulated time the arena is next published at.
    arena_due: f64,
}

impl Bridge {
    /// Bridges `world` to the bus of `ctx`, on the topics its table names (every name of
    /// [`SimulationBridge::default_topics`](mecha10_core::NodeImpl::default_topics)). With
    /// `camera` off no frame is rendered. A command older than `command_timeout` simulated
    /// seconds is replaced by zero, and so is every command while the e-stop is engaged.
    pub(crate) async fn new(
        ctx: &Context,
        world: World,
        camera: bool,
        command_timeout: f64,
    ) -> anyhow::Result<Bridge> {
        let output = |name: &'static str| async move {
            let topic = ctx.published_topic(name)?;
            ctx.publisher(topic).await
        };
        let outputs = Outputs {
            odom: output("odom").await?,
            obstacle: output("obstacle").await?,
            scan: output("scan").await?,
            imu: output("imu").await?,
            state: output("state").await?,
            camera: output("camera").await?,
            arena: output("arena").await?,
        };
        let cmd_vel_topic = ctx.subscribed_topic("cmd_vel")?.clone();
        let estop_topic = ctx.subscribed_topic("estop")?.clone();
        let world_arena = world.environment().arena();
        Ok(Bridge {
            ctx: ctx.clone(),
            cmd_vel_topic,
            estop_topic,
            estop: false,
            world,
            outputs,
            command: Twist::ZERO,
            command_at: None,
            command_timeout,
            timed_out: false,
            camera,
            image: Image::default(),
            arena: world_arena,
            arena_due: 0.0,
        })
    }

    /// The world.
    pub(crate) fn world(&self) -> &World {
        &self.world
    }

    /// The world, by value.
    pub(crate) fn into_world(self) -> World {
        self.world
    }

    /// The command the next step applies: zero while the e-stop is engaged; else the latest
    /// on `cmd_vel`, or zero when none came for longer than the timeout (a safety stop: a
    /// crashed or stalled controller must not leave the rover driving).
    ///
    /// A release forgets the last command, as teleop's does: the rover moves again only on
    /// a `cmd_vel` received after it. The e-stop is drained before `cmd_vel`, so every
    /// command drained in the step of a release may have been sent before it, and none of
    /// them drives.
    pub(crate) fn command(&mut self) -> Twist {
        let now = self.world.time();
        let released = self.drain_estop();
        self.drain_commands(now);
        if self.estop || released {
            self.command = Twist::ZERO;
            self.command_at = None;
            self.timed_out = false;
            return Twist::ZERO;
        }
        match self.command_at {
            Some(at) if now - at <= self.command_timeout + 1e-9 => self.command,
            Some(_) => {
                if !self.timed_out && self.command != Twist::ZERO {
                    tracing::info!(
                        "no {} for {} s: stopping the rover",
                        self.cmd_vel_topic,
                        self.command_timeout
                    );
                }
                self.timed_out = true;
                Twist::ZERO
            }
            None => Twist::ZERO,
        }
    }

    /// Takes every waiting e-stop message; whether one of them released an engaged e-stop.
    fn drain_estop(&mut self) -> bool {
        let mut released = false;
        loop {
            match self.ctx.try_recv::<EStop>("estop") {
                Ok(Some(EStop { engaged })) => {
                    if engaged != self.estop {
                        if engaged {
                            tracing::warn!("e-stop engaged: the rover is held still");
                        } else {
                            tracing::warn!("e-stop released");
                            released = true;
                        }
                    }
                    self.estop = engaged;
                }
                Ok(None) => break,
                // As teleop does, a message that does not decode changes nothing; the rest waits
                // for the next step.
                Err(e) => {
                    tracing::warn!("ignoring a bad {}: {e}", self.estop_topic);
                    break;
                }
            }
        }
        released
    }

    /// Takes every waiting `cmd_vel`, the latest kept as received at `now`.
    fn drain_commands(&mut self, now: f64) {
        loop {
            match self.ctx.try_recv::<Twist>("cmd_vel") {
                Ok(Some(twist)) => {
                    self.command = twist;
                    self.command_at = Some(now);
                    self.timed_out = false;
                }
                Ok(None) => break,
                // The rest waits for the next step: an error never loops here.
                Err(e) => {
                    tracing::warn!("ignoring a bad {}: {e}", self.cmd_vel_topic);
                    break;
                }
            }
        }
    }

    /// One physics step under the current command, then every output that fell due.
    pub(crate) async fn step(&mut self) -> anyhow::Result<StepInfo> {
        let command = self.command();
        let info = self.world.step(command);
        self.publish(info.due).await?;
        Ok(info)
    }

    /// Publishes every output, as at the start of a run, so that subscribers have readings
    /// before the first step.
    pub(crate) async fn publish_all(&mut self) -> anyhow::Result<()> {
        let all = mecha10_sim::Due {
            odometry: true,
            state: true,
            obstacle: true,
            scan: true,
            imu: true,
            camera: true,
        };
        self.publish(all).await
    }

    async fn publish(&mut self, due: mecha10_sim::Due) -> anyhow::Result<()> {
        let o = &self.outputs;
        if due.odometry {
            o.odom.publish_json(&self.world.odometry()).await?;
        }
        if due.obstacle {
            o.obstacle
                .publish_json(&self.world.obstacle_distance())
                .await?;
        }
        if due.imu {
            o.imu.publish_json(&self.world.imu()).await?;
        }
        if due.scan {
            o.scan.publish_json(&self.world.laser_scan()).await?;
        }
        if due.state {
            o.state.publish_json(&self.world.state()).await?;
        }
        if due.camera && self.camera && self.world.render_camera_into(&mut self.image) {
            let mut frame = o.camera.buffer(self.image.frame_len());
            self.image.write_frame(&mut frame);
            o.camera.publish_buffer(frame).await?;
        }
        let now = self.world.time();
        if now + 1e-9 >= self.arena_due {
            o.arena.publish_json(&self.arena).await?;
            self.arena_due = now + ARENA_EVERY;
        }
        Ok(())
    }
}
