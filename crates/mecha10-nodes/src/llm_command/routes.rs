//! Where the node's moves and loads go: [`Route`] and the topics of [`Routes`].

use mecha10_core::messaging::TopicPath;
use mecha10_core::{invalid_field, Context, Receiver, TopicsConfig};
use serde_json::Value;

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

/// Where teleop's status is heard: the context's `teleop_status` input when the table names
/// it (read even when `drive` does not look at it, so that an unread queue never holds
/// teleop's publisher back), else, for `drive: auto`, a subscription of its own to the
/// default topic.
pub(super) enum TeleopStatus {
    Named,
    Own(Receiver<Value>),
}

impl TeleopStatus {
    /// How `ctx` hears teleop; `None` when nothing needs to.
    pub(super) async fn open(
        ctx: &Context,
        routes: &Routes,
        wanted: bool,
    ) -> anyhow::Result<Option<TeleopStatus>> {
        if ctx.topics().subscribe_path("teleop_status").is_some() {
            return Ok(Some(TeleopStatus::Named));
        }
        if !wanted {
            return Ok(None);
        }
        let own = ctx
            .subscribe_topic(&routes.teleop_status, Default::default())
            .await?;
        Ok(Some(TeleopStatus::Own(own)))
    }

    /// Resolves when a status arrives (whatever it holds: any message says teleop runs);
    /// `None` when the node is stopping.
    pub(super) async fn next(&mut self, ctx: &Context) -> Option<()> {
        match self {
            TeleopStatus::Named => match ctx.recv::<Value>("teleop_status").await {
                Ok(None) => None,
                Ok(Some(_)) | Err(_) => Some(()),
            },
            TeleopStatus::Own(rx) => rx.recv().await.map(|_| ()),
        }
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

    #[tokio::test]
    async fn teleops_status_is_read_from_the_tables_input_or_a_subscription_of_its_own() {
        use mecha10_core::messaging::Bus;
        let bus = Bus::in_process();
        let teleop = Context::builder("teleop")
            .bus(bus.clone())
            .build()
            .await
            .unwrap();
        let defaults = super::super::default_topics();
        let named = Context::builder("llm-command")
            .bus(bus.clone())
            .topics(defaults.clone())
            .build()
            .await
            .unwrap();
        let spec_form = Context::builder("llm-command")
            .bus(bus.clone())
            .build()
            .await
            .unwrap();
        let routes = Routes::of(&defaults, &defaults).unwrap();
        let mut from_table = TeleopStatus::open(&named, &routes, false)
            .await
            .unwrap()
            .expect("the table's input, whatever `drive` says");
        assert!(matches!(from_table, TeleopStatus::Named));
        assert!(TeleopStatus::open(&spec_form, &routes, false)
            .await
            .unwrap()
            .is_none());
        let mut own = TeleopStatus::open(&spec_form, &routes, true)
            .await
            .unwrap()
            .expect("a subscription of its own");
        teleop
            .publish_to("/teleop/status", &serde_json::json!({"active": null}))
            .await
            .unwrap();
        assert_eq!(from_table.next(&named).await, Some(()));
        assert_eq!(own.next(&spec_form).await, Some(()));
        assert_eq!(named.dropped().iter().map(|d| d.dropped).sum::<u64>(), 0);
    }
}
