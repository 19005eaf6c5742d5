//! What built-in actions touch outside the tree: velocity topics they command and sensor
//! topics they read, shared by every action on the same topic.
//!
//! Commands are collected during a tick and published once per topic when the tick ends.
//! A command given while ticking wins over the zero that a finished or halted motion
//! action leaves behind, so a higher-priority branch that takes over a running `wander` is
//! not undercut by `wander`'s stop.
//!
//! A velocity topic is resolved through the context's topic table when the tree binds to it
//! ([`command_topic`]): the executor's `topics` entry `cmd_vel` moves what the motion actions
//! command on `/motor/cmd_vel`.

use std::sync::Arc;

use mecha10_core::messages::{topics, Twist};
use mecha10_core::messaging::{Publisher, TopicPath};
use mecha10_core::{Context, TopicsConfig, Watch};
use serde_json::Value;

/// The semantic name of the built-in motion actions' default topic, `/motor/cmd_vel`, in
/// the topic table of the context that ticks the tree (the behavior executor's `topics`).
pub const CMD_VEL_NAME: &str = "cmd_vel";

/// Where a built-in motion action whose file names `written` commands, given the topic table
/// `table` of the context that ticks it: the default `/motor/cmd_vel` goes where `table`
/// publishes [`CMD_VEL_NAME`] (as written when the table has no such entry); any other path
/// is used as written.
///
/// ```
/// use mecha10_behavior_runtime::command_topic;
/// use mecha10_core::{messaging::TopicPath, TopicsConfig};
///
/// let table = TopicsConfig::new(&[("cmd_vel", "/robot2/cmd_vel")], &[]);
/// let default = TopicPath::new("/motor/cmd_vel")?;
/// let other = TopicPath::new("/teleop/behavior")?;
/// assert_eq!(command_topic(&table, &default).as_str(), "/robot2/cmd_vel");
/// assert_eq!(command_topic(&table, &other).as_str(), "/teleop/behavior");
/// assert_eq!(command_topic(&TopicsConfig::default(), &default).as_str(), "/motor/cmd_vel");
/// # Ok::<(), mecha10_core::messaging::Error>(())
/// ```
pub fn command_topic(table: &TopicsConfig, written: &TopicPath) -> TopicPath {
    if written.as_str() == topics::CMD_VEL {
        if let Some(remapped) = table.publish_path(CMD_VEL_NAME) {
            return remapped.clone();
        }
    }
    written.clone()
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Pending {
    Nothing,
    /// A motion action stopped: command zero unless someone commands something else.
    Release,
    Command(Twist),
}

#[derive(Debug)]
struct CommandSlot {
    /// The topic as the tree's file names it.
    path: TopicPath,
    /// The slot that publishes for this one: itself, or the first slot whose topic resolved
    /// to the same one, so that a topic still gets one command per tick.
    target: u32,
    publisher: Option<Arc<Publisher>>,
    pending: Pending,
}

struct SensorSlot {
    path: TopicPath,
    watch: Option<Watch>,
    /// Which message `value` was decoded from: publisher, sequence number, timestamp.
    seen: Option<(Arc<str>, u64, u64)>,
    value: Option<Value>,
    refreshed_at: u64,
}

impl std::fmt::Debug for SensorSlot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SensorSlot")
            .field("path", &self.path)
            .finish()
    }
}

/// The topics of one tree.
#[derive(Debug, Default)]
pub(crate) struct Io {
    commands: Vec<CommandSlot>,
    sensors: Vec<SensorSlot>,
    bound: bool,
    /// Counts ticks so each sensor is read at most once per tick.
    tick: u64,
}

impl Io {
    /// The slot of the velocity topic `path`, created on first use.
    pub(crate) fn command_slot(&mut self, path: &TopicPath) -> u32 {
        if let Some(i) = self.commands.iter().position(|c| c.path == *path) {
            return i as u32;
        }
        self.commands.push(CommandSlot {
            path: path.clone(),
            target: self.commands.len() as u32,
            publisher: None,
            pending: Pending::Nothing,
        });
        (self.commands.len() - 1) as u32
    }

    /// The slot of the sensor topic `path`, created on first use.
    pub(crate) fn sensor_slot(&mut self, path: &TopicPath) -> u32 {
        if let Some(i) = self.sensors.iter().position(|s| s.path == *path) {
            return i as u32;
        }
        self.sensors.push(SensorSlot {
            path: path.clone(),
            watch: None,
            seen: None,
            value: None,
            refreshed_at: u64::MAX,
        });
        (self.sensors.len() - 1) as u32
    }

    /// The velocity topics of the command slots as the file names them, in slot order.
    pub(crate) fn command_paths(&self) -> impl Iterator<Item = &str> {
        self.commands.iter().map(|c| c.path.as_str())
    }

    /// The velocity topics of the command slots as the file names them, in slot order.
    pub(crate) fn command_topics(&self) -> impl Iterator<Item = &TopicPath> {
        self.commands.iter().map(|c| &c.path)
    }

    /// The sensor topics of the sensor slots, in slot order.
    pub(crate) fn sensor_paths(&self) -> impl Iterator<Item = &str> {
        self.sensors.iter().map(|s| s.path.as_str())
    }

    /// Commands `twist` on the topic of `slot` at the end of this tick.
    #[inline]
    pub(crate) fn command(&mut self, slot: u32, twist: Twist) {
        if let Some(c) = self.target_of(slot) {
            c.pending = Pending::Command(twist);
        }
    }

    /// Commands zero on the topic of `slot` at the end of this tick, unless something
    /// else is commanded there during the tick.
    #[inline]
    pub(crate) fn release(&mut self, slot: u32) {
        if let Some(c) = self.target_of(slot) {
            if c.pending == Pending::Nothing {
                c.pending = Pending::Release;
            }
        }
    }

    #[inline]
    fn target_of(&mut self, slot: u32) -> Option<&mut CommandSlot> {
        let target = self.commands.get(slot as usize)?.target;
        self.commands.get_mut(target as usize)
    }

    /// The latest message on the sensor topic of `slot`, decoded once per message.
    pub(crate) fn sensor_value(&mut self, slot: u32) -> Option<&Value> {
        let tick = self.tick;
        let sensor = self.sensors.get_mut(slot as usize)?;
        if sensor.refreshed_at != tick {
            sensor.refreshed_at = tick;
            if let Some(envelope) = sensor.watch.as_ref().and_then(Watch::latest) {
                let key = (
                    envelope.publisher.clone(),
                    envelope.seq,
                    envelope.timestamp_ns,
                );
                if sensor.seen.as_ref() != Some(&key) {
                    sensor.value = envelope.decode::<Value>().ok();
                    sensor.seen = Some(key);
                }
            }
        }
        sensor.value.as_ref()
    }

    /// Starts a tick: sensors are read afresh from now on.
    #[inline]
    pub(crate) fn begin_tick(&mut self) {
        self.tick = self.tick.wrapping_add(1);
    }

    /// Whether publishers and watches are declared.
    #[inline]
    pub(crate) fn is_bound(&self) -> bool {
        self.bound
    }

    /// Declares the publishers, on the topics `ctx`'s table resolves the velocity topics to,
    /// and the watches.
    pub(crate) async fn bind(&mut self, ctx: &Context) -> Result<(), mecha10_core::Error> {
        let resolved: Vec<TopicPath> = self
            .commands
            .iter()
            .map(|c| command_topic(ctx.topics(), &c.path))
            .collect();
        for (i, topic) in resolved.iter().enumerate() {
            let first = resolved.iter().position(|t| t == topic).unwrap_or(i);
            let c = &mut self.commands[i];
            c.target = first as u32;
            c.publisher = match first == i {
                true => Some(ctx.publisher(topic).await?),
                false => None,
            };
        }
        for s in &mut self.sensors {
            s.watch = Some(ctx.watch_topic(&s.path).await?);
        }
        self.bound = true;
        Ok(())
    }

    /// Whether this tick commanded anything yet to publish.
    #[inline]
    pub(crate) fn has_pending(&self) -> bool {
        self.commands.iter().any(|c| c.pending != Pending::Nothing)
    }

    /// Publishes what this tick commanded, once per topic.
    pub(crate) async fn flush(&mut self) -> Result<(), mecha10_core::messaging::Error> {
        let mut result = Ok(());
        for c in &mut self.commands {
            let twist = match std::mem::replace(&mut c.pending, Pending::Nothing) {
                Pending::Nothing => continue,
                Pending::Release => Twist::ZERO,
                Pending::Command(twist) => twist,
            };
            if let Some(publisher) = &c.publisher {
                if let Err(e) = publisher.publish_json(&twist).await {
                    result = result.and(Err(e));
                }
            }
        }
        result
    }

    /// Forgets commands not yet published.
    pub(crate) fn clear_pending(&mut self) {
        for c in &mut self.commands {
            c.pending = Pending::Nothing;
        }
    }
}
