/** List filters kept in the page's query string, so that a filtered list can be shared and reloaded. */
import { useSearchParams } from "react-router-dom";

export function useUrlFilter(): [URLSearchParams, (key: string, value: string) => void] {
  const [params, setParams] = useSearchParams();
  const setFilter = (key: string, value: string) => {
    const next = new URLSearchParams(params);
    if (value) next.set(key, value); else next.delete(key);
    setParams(next, { replace: true });
  };
  return [params, setFilter];
}
