//! Where the node's moves and loads go: [`Route`] and the topics of [`Routes`].

use mecha10_core::messaging::TopicPath;
use mecha10_core::{invalid_field, TopicsConfig};

/// Where a move goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Route {
    Teleop,
    Motor,
}

/// The node's optional topics, resolved once: the context's table, else the defaults
/// (a file may name only `command_in` and `response_out`).
#[derive(Debug, Clone)]
pub(super) struct Routes {
    pub(super) cmd_vel: TopicPath,
    pub(super) teleop_cmd: TopicPath,
    pub(super) behavior_control: TopicPath,
    pub(super) teleop_status: TopicPath,
}

impl Routes {
    /// The routes of `table`, with `defaults` for the names it leaves out.
    pub(super) fn of(table: &TopicsConfig, defaults: &TopicsConfig) -> anyhow::Result<Routes> {
        let publish = |name: &str| {
            table
                .publish_path(name)
                .or_else(|| defaults.publish_path(name))
                .cloned()
                .ok_or_else(|| invalid_field("topics", format!("no `{name}` topic")))
        };
        let subscribe = |name: &str| {
            table
                .subscribe_path(name)
                .or_else(|| defaults.subscribe_path(name))
                .cloned()
                .ok_or_else(|| invalid_field("topics", format!("no `{name}` topic")))
        };
        Ok(Routes {
            cmd_vel: publish("cmd_vel")?,
            teleop_cmd: publish("teleop_cmd")?,
            behavior_control: publish("behavior_control")?,
            teleop_status: subscribe("teleop_status")?,
        })
    }

    /// The topic moves on `route` go to.
    pub(super) fn topic(&self, route: Route) -> &TopicPath {
        match route {
            Route::Teleop => &self.teleop_cmd,
            Route::Motor => &self.cmd_vel,
        }
    }

    /// The route whose topic is `topic`, if any.
    pub(super) fn route_of(&self, topic: &str) -> Option<Route> {
        [Route::Teleop, Route::Motor]
            .into_iter()
            .find(|r| self.topic(*r).as_str() == topic)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tables_entries_win_and_the_defaults_fill_in() {
        let defaults = super::super::default_topics();
        let table = TopicsConfig::new(
            &[("cmd_vel", "/robot2/cmd_vel")],
            &[("teleop_status", "/robot2/teleop/status")],
        );
        let routes = Routes::of(&table, &defaults).unwrap();
        assert_eq!(routes.topic(Route::Motor).as_str(), "/robot2/cmd_vel");
        assert_eq!(routes.topic(Route::Teleop).as_str(), "/teleop/cmd");
        assert_eq!(routes.behavior_control.as_str(), "/behavior/control");
        assert_eq!(routes.teleop_status.as_str(), "/robot2/teleop/status");
        assert_eq!(routes.route_of("/robot2/cmd_vel"), Some(Route::Motor));
        assert_eq!(routes.route_of("/motor/cmd_vel"), None);
    }
}
