/** One per page: an error thrown while a page renders shows what failed and a way on, never a blank page. */
import { Component, type ErrorInfo, type ReactNode } from "react";
import { Link } from "react-router-dom";

interface Props {
  page: string;
  children: ReactNode;
}

export class ErrorBoundary extends Component<Props, { error: Error | null }> {
  state = { error: null as Error | null };

  static getDerivedStateFromError(error: Error) {
    return { error };
  }

  componentDidCatch(error: Error, info: ErrorInfo) {
    console.error(`the ${this.props.page} page failed`, error, info.componentStack);
  }

  render() {
    if (!this.state.error) return this.props.children;
    return (
      <section role="alert" className="problem page-error">
        <h1>The {this.props.page} page could not be shown</h1>
        <p>{this.state.error.message}</p>
        <p>
          <button type="button" onClick={() => this.setState({ error: null })}>Try again</button>{" "}
          <Link to="/subjects">Go to the subjects</Link>
        </p>
      </section>
    );
  }
}
